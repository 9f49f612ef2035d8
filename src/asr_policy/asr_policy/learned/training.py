"""Offline IQL training of the paper's actor and twin critic (IV.C) on recorded transitions, with checkpoints.

One update, in CORL's order: V by the expectile loss to the target critic's min(Q1, Q2) at the
taken action; Q1 and Q2 by MSE to r + gamma (1 - done) V(s') (the current critic's V, before
this update); Polyak average into the target critic; the actor by the advantage-weighted and
plain cross entropy plus the MMD of eq. 20 (``losses``).

The critic's V and Q heads share its encoder. The V loss trains the V head only: in IQL V is
a separate network whose features never enter Q, and letting the expectile loss's asymmetric
gradient shape the encoder would bias the features the Q heads read towards V's upper
expectile; the encoder learns from the Bellman regression alone.

A checkpoint holds everything a resumed run needs to continue bit for bit on a CPU (CUDA's
atomic adds, as in gather's backward, may differ in the last bits): the weights, both
optimisers, the numpy, torch and MMD sampling RNG states and the step; ``policy.pt`` beside it
holds the actor alone (``model_file``). The actor's learning rate follows a closed-form cosine
decay over ``TrainConfig.steps``.
"""

from __future__ import annotations

import copy
import csv
import math
import os
from pathlib import Path
from typing import NamedTuple

import numpy as np
import torch
from matplotlib.figure import Figure
from tqdm import tqdm

from asr_common.graph_layout import FEATURE_DIM
from asr_policy.learned.dataset import TransitionBatch, TransitionSet
from asr_policy.learned.losses import IqlConfig, actor_loss, node_mmd, q_loss, q_target, taken, value_loss
from asr_policy.learned.model_file import (
    FORMAT_VERSION,
    CheckpointError,
    load_into,
    policy_state,
    read_checkpoint,
    write_state,
)
from asr_policy.learned.network import Actor, Critic, NetworkConfig

MODEL_FILE = 'model.pt'
POLICY_FILE = 'policy.pt'
LOG_FILE = 'losses.csv'
VALIDATION_FILE = 'validation.csv'
CURVES_FILE = 'loss_curves.png'
LOG_COLUMNS = ('step', 'v_loss', 'q_loss', 'actor_loss', 'aw', 'bc', 'mmd', 'weight', 'advantage', 'q', 'v',
               'actor_lr')
VALIDATION_COLUMNS = ('step', 'v_loss', 'q_loss', 'bc', 'advantage')
CURVE_TERMS = ('v_loss', 'q_loss', 'actor_loss', 'aw', 'bc', 'mmd', 'advantage', 'q')
CURVE_SMOOTHING = 50  # steps in the running mean of the curves
VALIDATION_BATCH = 128  # transitions scored on the held-out share at each checkpoint


class TrainConfig(NamedTuple):
    """A training run; ``mmd`` False is the paper's ablation without the MMD term (Fig. 7)."""

    steps: int = 8000  # as in the paper
    checkpoint_every: int = 500  # the paper evaluates a checkpoint every 500 steps
    seed: int = 0
    device: str = 'cpu'
    threads: int = 1  # torch's CPU threads: 1 when the simulator or nodes share the cores
    validation: float = 0.1  # share of the episodes held out for the validation losses
    iql: IqlConfig = IqlConfig()
    network: NetworkConfig = NetworkConfig()
    mmd: bool = True


class TrainResult(NamedTuple):
    model: Path
    checkpoints: tuple[Path, ...]
    log: Path
    curves: Path
    steps: int  # the last step trained
    trained: int  # updates made by this call (fewer than steps after a resume)


class Learner(NamedTuple):
    actor: Actor
    critic: Critic
    target: Critic
    actor_optimizer: torch.optim.Adam
    critic_optimizer: torch.optim.Adam


class Rngs(NamedTuple):
    sampling: np.random.Generator  # draws the batches
    mmd: torch.Generator  # draws the MMD's node subsets (CPU)


def build_learner(config: TrainConfig, *, device: torch.device | str) -> Learner:
    """Fresh actor, critic, target critic (a copy, without gradients) and their Adam optimisers."""
    torch.manual_seed(config.seed)
    actor = Actor(config.network, device=device)
    critic = Critic(config.network, device=device)
    target = copy.deepcopy(critic).requires_grad_(False)
    return Learner(actor, critic, target, torch.optim.Adam(actor.parameters(), lr=config.iql.lr),
                   torch.optim.Adam(critic.parameters(), lr=config.iql.lr))


def cosine_lr(config: TrainConfig, step: int) -> float:
    """The actor's learning rate for update ``step`` (0-based): cosine from lr to 0 over the run, like CORL."""
    return config.iql.lr * 0.5 * (1.0 + math.cos(math.pi * min(step, config.steps) / max(config.steps, 1)))


def _check_actions(batch: TransitionBatch) -> None:
    feasible = batch.states.candidate_mask.gather(1, batch.actions[:, None])
    if not bool(feasible.all()):
        raise ValueError('A transition takes a candidate that its graph marks as unreachable or padding.')


def critic_update(learner: Learner, batch: TransitionBatch, iql: IqlConfig) -> tuple[torch.Tensor, dict[str, float]]:
    """One V and Q step and the Polyak update; returns the advantage (B,) for the actor, detached."""
    actions = batch.actions
    with torch.no_grad():
        target = learner.target(batch.states)
        target_q = torch.minimum(taken(target.q1, actions), taken(target.q2, actions))
        next_v = learner.critic(batch.next_states).v
    critic = learner.critic(batch.states)
    v_loss = value_loss(critic.v, target_q, tau=iql.tau)
    bellman = q_target(batch.rewards, next_v, batch.dones, gamma=iql.gamma)
    q1, q2 = taken(critic.q1, actions), taken(critic.q2, actions)
    q_value = q_loss(q1, q2, bellman)
    learner.critic_optimizer.zero_grad(set_to_none=True)
    v_loss.backward(inputs=list(learner.critic.v.parameters()), retain_graph=True)  # V head only (module doc)
    q_value.backward()
    learner.critic_optimizer.step()
    with torch.no_grad():
        for kept, live in zip(learner.target.parameters(), learner.critic.parameters()):
            kept.lerp_(live, iql.polyak)
    advantage = (target_q - critic.v).detach()
    terms = {'v_loss': v_loss.item(), 'q_loss': q_value.item(), 'advantage': advantage.mean().item(),
             'q': (0.5 * (q1 + q2)).mean().item(), 'v': critic.v.mean().item()}
    return advantage, terms


def update(learner: Learner, batch: TransitionBatch, *, config: TrainConfig, generator: torch.Generator,
           actor_lr: float) -> dict[str, float]:
    """One IQL update of critic, target critic and actor on ``batch``; every loss term for the log."""
    _check_actions(batch)
    advantage, terms = critic_update(learner, batch, config.iql)
    actor = learner.actor(batch.states)
    embeddings = actor.embeddings
    use_mmd = config.mmd and config.network.bev_injection  # without injection, after == before: MMD is 0
    mmd_term = node_mmd(embeddings.before, embeddings.after, batch.states.node_mask,
                        generator=generator) if use_mmd else None
    loss = actor_loss(actor.logits, batch.actions, advantage, mmd_term=mmd_term, config=config.iql)
    for group in learner.actor_optimizer.param_groups:
        group['lr'] = actor_lr
    learner.actor_optimizer.zero_grad(set_to_none=True)
    loss.total.backward()
    learner.actor_optimizer.step()
    terms.update(actor_loss=loss.total.item(), aw=loss.aw.item(), bc=loss.bc.item(), mmd=loss.mmd.item(),
                 weight=loss.weight.item(), actor_lr=actor_lr)
    return terms


@torch.no_grad()
def validation_terms(learner: Learner, batch: TransitionBatch, iql: IqlConfig) -> dict[str, float]:
    """The V, Q and cross-entropy losses on held-out transitions, nothing updated."""
    actions = batch.actions
    target = learner.target(batch.states)
    target_q = torch.minimum(taken(target.q1, actions), taken(target.q2, actions))
    critic = learner.critic(batch.states)
    bellman = q_target(batch.rewards, learner.critic(batch.next_states).v, batch.dones, gamma=iql.gamma)
    logits = learner.actor(batch.states).logits
    bc = torch.nn.functional.cross_entropy(logits, actions)
    return {'v_loss': value_loss(critic.v, target_q, tau=iql.tau).item(),
            'q_loss': q_loss(taken(critic.q1, actions), taken(critic.q2, actions), bellman).item(),
            'bc': bc.item(), 'advantage': (target_q - critic.v).mean().item()}


def _rng_state(rngs: Rngs) -> dict:
    state = {'numpy': rngs.sampling.bit_generator.state, 'mmd': rngs.mmd.get_state(), 'torch': torch.get_rng_state()}
    if torch.cuda.is_available():
        state['cuda'] = torch.cuda.get_rng_state_all()
    return state


def save_checkpoint(path: Path, learner: Learner, *, step: int, config: TrainConfig, graph_kind: str,
                    rngs: Rngs, sources: tuple[str, ...] = ()) -> dict:
    """Write the whole training state to ``path`` (``write_state``) and return it."""
    state = {'version': FORMAT_VERSION, 'feature_dim': FEATURE_DIM, 'network': config.network._asdict(),
             'graph_kind': graph_kind, 'step': step, 'actor': learner.actor.state_dict(),
             'critic': learner.critic.state_dict(), 'target': learner.target.state_dict(),
             'actor_optimizer': learner.actor_optimizer.state_dict(),
             'critic_optimizer': learner.critic_optimizer.state_dict(), 'rng': _rng_state(rngs),
             'iql': config.iql._asdict(), 'seed': config.seed, 'mmd': config.mmd, 'sources': list(sources)}
    write_state(path, state)
    return state


def _resume(output: Path, learner: Learner, rngs: Rngs, *, config: TrainConfig, graph_kind: str,
            device: torch.device | str) -> int:
    """Load ``output``/model.pt into the learner and the RNGs; the step it had reached."""
    state, checkpoint = read_checkpoint(output / MODEL_FILE, device=device)
    if not checkpoint.resumable:
        raise CheckpointError(f"'{checkpoint.path}' is a policy file without the training state; it cannot be resumed.")
    if checkpoint.network != config.network:
        raise CheckpointError(f"'{checkpoint.path}' was trained with {checkpoint.network}, not {config.network}.")
    if checkpoint.graph_kind != graph_kind:
        raise CheckpointError(f"'{checkpoint.path}' was trained on {checkpoint.graph_kind} graphs, "
                              f'but this dataset holds {graph_kind} graphs.')
    for name in ('actor', 'critic', 'target', 'actor_optimizer', 'critic_optimizer'):
        load_into(getattr(learner, name), state[name], checkpoint.path)
    rng = state['rng']
    rngs.sampling.bit_generator.state = rng['numpy']
    rngs.mmd.set_state(rng['mmd'].cpu())
    torch.set_rng_state(rng['torch'].cpu())
    if 'cuda' in rng and torch.cuda.is_available():
        torch.cuda.set_rng_state_all([s.cpu() for s in rng['cuda']])
    return checkpoint.step


class _Log:
    """The per-step CSV and the validation CSV, kept in memory for the curves; rows past ``start`` dropped."""

    def __init__(self, output: Path, *, start: int) -> None:
        self.paths = (output / LOG_FILE, output / VALIDATION_FILE)
        self.rows = tuple(self._read(path, start) for path in self.paths)
        for path, rows, columns in zip(self.paths, self.rows, (LOG_COLUMNS, VALIDATION_COLUMNS)):
            with path.open('w', newline='') as stream:
                writer = csv.DictWriter(stream, fieldnames=columns)
                writer.writeheader()
                writer.writerows(rows)
        self.streams = tuple(path.open('a', newline='') for path in self.paths)
        self.writers = tuple(csv.DictWriter(s, fieldnames=c) for s, c in
                             zip(self.streams, (LOG_COLUMNS, VALIDATION_COLUMNS)))

    @staticmethod
    def _read(path: Path, start: int) -> list[dict[str, float]]:
        if start == 0 or not path.is_file():
            return []
        with path.open(newline='') as stream:
            rows = [{k: int(v) if k == 'step' else float(v) for k, v in row.items()}
                    for row in csv.DictReader(stream)]
        return [row for row in rows if row['step'] <= start]

    def add(self, which: int, row: dict[str, float]) -> None:
        self.rows[which].append(row)
        self.writers[which].writerow(row)

    def flush(self) -> None:
        for stream in self.streams:
            stream.flush()

    def close(self) -> None:
        for stream in self.streams:
            stream.close()


def _split(dataset: TransitionSet, config: TrainConfig) -> tuple[TransitionSet, TransitionSet | None]:
    if config.validation <= 0:
        return dataset, None
    return dataset.split(validation=config.validation, rng=np.random.default_rng([config.seed, 1]))


def _check(config: TrainConfig, dataset: TransitionSet, output: Path, resume: bool) -> None:
    if config.steps < 1 or config.checkpoint_every < 1 or config.iql.batch < 1 or config.threads < 1:
        raise ValueError('Steps, checkpoint interval, batch size and threads must all be positive.')
    if len(dataset) == 0:
        raise ValueError('The dataset holds no transitions to train on.')
    if not resume and (output / MODEL_FILE).exists():
        raise ValueError(f"'{output}' already holds a model; resume it or choose another output folder.")


def train(dataset: TransitionSet, *, output: Path, config: TrainConfig = TrainConfig(), resume: bool = False,
          progress: bool = False) -> TrainResult:
    """Train for ``config.steps`` IQL updates (continuing ``output``'s model.pt when ``resume``)."""
    output = Path(output)
    _check(config, dataset, output, resume)
    output.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(config.threads)
    device = torch.device(config.device)
    graph_kind = dataset.stats.graph_kind
    learner = build_learner(config, device=device)
    rngs = Rngs(np.random.default_rng(config.seed), torch.Generator().manual_seed(config.seed))
    start = _resume(output, learner, rngs, config=config, graph_kind=graph_kind, device=device) if resume else 0
    training, held_out = _split(dataset, config)
    log = _Log(output, start=start)
    saved: list[Path] = []
    bar = tqdm(total=config.steps, initial=min(start, config.steps), disable=not progress, unit='step')
    try:
        for step in range(start, config.steps):
            batch = training.sample(config.iql.batch, rng=rngs.sampling, reward_scale=config.iql.reward_scale,
                                    device=device)
            terms = update(learner, batch, config=config, generator=rngs.mmd, actor_lr=cosine_lr(config, step))
            log.add(0, {'step': step + 1, **terms})
            bar.update(1)
            bar.set_postfix(q=f"{terms['q_loss']:.3g}", v=f"{terms['v_loss']:.3g}", bc=f"{terms['bc']:.3g}",
                            refresh=False)
            if (step + 1) % config.checkpoint_every == 0 or step + 1 == config.steps:
                saved.append(_checkpoint(output, learner, log, held_out, step=step + 1, config=config,
                                         graph_kind=graph_kind, rngs=rngs, device=device,
                                         sources=dataset.stats.sources))
    finally:
        bar.close()
        log.close()
    return TrainResult(output / MODEL_FILE, tuple(saved), output / LOG_FILE, output / CURVES_FILE,
                       max(start, config.steps), max(config.steps - start, 0))


def _checkpoint(output: Path, learner: Learner, log: _Log, held_out: TransitionSet | None, *, step: int,
                config: TrainConfig, graph_kind: str, rngs: Rngs, device: torch.device,
                sources: tuple[str, ...]) -> Path:
    """Validation losses, checkpoint_<step>.pt, model.pt, policy.pt and the curves; the checkpoint's path."""
    if held_out is not None and len(held_out):
        batch = held_out.sample(min(VALIDATION_BATCH, len(held_out)), rng=np.random.default_rng([config.seed, step]),
                                reward_scale=config.iql.reward_scale, device=device)
        log.add(1, {'step': step, **validation_terms(learner, batch, config.iql)})
    log.flush()
    path = output / f'checkpoint_{step}.pt'
    state = save_checkpoint(path, learner, step=step, config=config, graph_kind=graph_kind, rngs=rngs,
                            sources=sources)
    write_state(output / MODEL_FILE, state)
    write_state(output / POLICY_FILE, policy_state(state))
    plot_curves(log.rows[0], log.rows[1], output / CURVES_FILE)
    return path


def plot_curves(rows: list[dict[str, float]], held_out: list[dict[str, float]], path: Path) -> None:
    """One panel per logged term: each step's value, its running mean over 50 steps and the validation points."""
    figure = Figure(figsize=(16, 7), layout='constrained')
    for panel, name in zip(figure.subplots(2, 4).flat, CURVE_TERMS):
        steps = np.array([row['step'] for row in rows])
        values = np.array([row[name] for row in rows])
        panel.plot(steps, values, color='tab:blue', alpha=0.3, linewidth=0.6)
        if len(values) >= CURVE_SMOOTHING:
            mean = np.convolve(values, np.ones(CURVE_SMOOTHING) / CURVE_SMOOTHING, mode='valid')
            panel.plot(steps[CURVE_SMOOTHING - 1:], mean, color='tab:blue', label='training (running mean)')
        if held_out and name in held_out[0]:
            panel.plot([r['step'] for r in held_out], [r[name] for r in held_out], 'o-', color='tab:orange',
                       label='validation')
        panel.set_title(name)
        panel.set_xlabel('step')
        if name in ('v_loss', 'q_loss', 'aw'):
            panel.set_yscale('symlog', linthresh=1e-3)
        if name == CURVE_TERMS[0] and panel.get_legend_handles_labels()[0]:
            panel.legend(fontsize='small')
    partial = path.with_name(path.name + '.partial.png')
    figure.savefig(partial, dpi=90)
    os.replace(partial, path)
