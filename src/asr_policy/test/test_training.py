"""IQL training on synthetic graphs whose best candidate is known, checkpoints, exact resume and load_actor."""

from __future__ import annotations

import copy
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch

from asr_common.graph_layout import FEATURE_DIM, Feature, NodeType
from asr_policy.learned.batch import collate
from asr_policy.learned.dataset import Transition, TransitionSet
from asr_policy.learned.dataset_file import save_dataset
from asr_policy.learned.losses import IqlConfig, q_loss, q_target, taken, value_loss
from asr_policy.learned.model_file import CheckpointError, load_actor, read_checkpoint
from asr_policy.learned.network import NetworkConfig
from asr_policy.learned.training import LOG_COLUMNS, TrainConfig, build_learner, critic_update, train
from asr_policy.observation import observation
from asr_policy.paths import reach_from
from asr_policy.train_cli import main

CANDIDATES = 4
SKELETON = 3
TRAVEL_WEIGHT = 5.0  # reward per metre of path, against 100 per unit of the frontier feature


def synthetic_graph(rng: np.random.Generator):
    """Robot 0 - skeleton 1..3 in a chain, candidates 4..7 each hanging off a skeleton node.

    One candidate sees much unexplored space (frontiers 0.8-1), the others little (0-0.3);
    returns the observation and each candidate's reward 100 frontiers - 5 x path length.
    """
    skeleton = np.c_[np.arange(1, SKELETON + 1), np.zeros(SKELETON), np.zeros(SKELETON)]
    anchors = rng.integers(1, SKELETON + 1, size=CANDIDATES)
    candidates = skeleton[anchors - 1] + np.c_[rng.uniform(-1, 1, (CANDIDATES, 2)), np.zeros(CANDIDATES)]
    positions = np.vstack([np.zeros((1, 3)), skeleton, candidates])
    edges = np.array([[k, k + 1] for k in range(SKELETON)] + [[a, SKELETON + 1 + c] for c, a in enumerate(anchors)])
    lengths = np.linalg.norm(positions[edges[:, 0]] - positions[edges[:, 1]], axis=1)
    frontiers = rng.uniform(0.0, 0.3, CANDIDATES)
    frontiers[rng.integers(CANDIDATES)] = rng.uniform(0.8, 1.0)
    features = np.zeros((len(positions), FEATURE_DIM))
    features[:, :3] = positions
    nodes = np.arange(SKELETON + 1, SKELETON + 1 + CANDIDATES)
    features[nodes, Feature.FRONTIERS] = frontiers
    types = [NodeType.ROBOT] + [NodeType.SKELETON] * SKELETON + [NodeType.VIEWPOINT] * CANDIDATES
    seen = observation(positions=positions, features=features, edges=edges, lengths=lengths, candidate_nodes=nodes,
                       exploration=np.zeros(CANDIDATES), exploitation=np.zeros(CANDIDATES), robot_node=0,
                       types=types)
    paths = reach_from(0, len(positions), edges, lengths).distances[nodes]
    return seen, 100.0 * frontiers - TRAVEL_WEIGHT * paths


def synthetic_set(episodes: int, *, seed: int, graph_kind: str = 'skeleton3d') -> TransitionSet:
    """Two-decision episodes of a uniformly random behaviour policy: BC alone cannot find the best candidate."""
    rng = np.random.default_rng(seed)
    transitions = []
    for episode in range(episodes):
        graphs = [synthetic_graph(rng) for _ in range(2)]
        for step, (seen, rewards) in enumerate(graphs):
            action = int(rng.integers(CANDIDATES))
            terminal = step == 1
            transitions.append(Transition(seen, action, float(rewards[action]), 0.0, terminal,
                                          None if terminal else graphs[1][0], f'e{episode}', step))
    return TransitionSet(transitions, graph_kind=graph_kind,
                         sources={f'e{episode}': f'synthetic:{episode}' for episode in range(episodes)})


TINY = NetworkConfig(width=16, gcn_layers=1, heads=2, bev_injection=False)


@pytest.mark.slow
def test_training_learns_to_pick_the_best_candidate(tmp_path: Path) -> None:
    torch.set_num_threads(1)
    # a faster target critic than IQL's 0.005 (0.05), so that 120 steps suffice: the target Qs the advantages
    # come from would otherwise have moved only 45 % of the way to the critic's
    config = TrainConfig(steps=120, checkpoint_every=60, seed=3, validation=0.1, network=TINY,
                         iql=IqlConfig(lr=1e-3, batch=32, polyak=0.05))
    result = train(synthetic_set(150, seed=0), output=tmp_path, config=config)
    assert [p.name for p in result.checkpoints] == ['checkpoint_60.pt', 'checkpoint_120.pt']
    assert result.model.is_file() and result.curves.is_file() and result.curves.stat().st_size > 10_000
    lines = result.log.read_text().splitlines()
    assert lines[0].split(',') == list(LOG_COLUMNS) and len(lines) == 121
    assert len((tmp_path / 'validation.csv').read_text().splitlines()) == 3

    actor, checkpoint = load_actor(result.model)
    assert checkpoint.step == 120 and checkpoint.graph_kind == 'skeleton3d' and checkpoint.network == TINY
    rng = np.random.default_rng(99)
    held_out = [synthetic_graph(rng) for _ in range(200)]
    with torch.no_grad():
        logits = actor(collate([seen for seen, _ in held_out])).logits
    accuracy = float((logits.argmax(1).numpy() == np.array([r.argmax() for _, r in held_out])).mean())
    assert accuracy > 1.0 / CANDIDATES + 0.45  # random picks the best a quarter of the time


def test_the_v_loss_trains_the_v_head_and_the_q_loss_the_shared_encoder() -> None:
    config = TrainConfig(network=TINY)
    learner = build_learner(config, device='cpu')
    critic, target = copy.deepcopy(learner.critic), copy.deepcopy(learner.target)
    batch = synthetic_set(6, seed=7).sample(8, rng=np.random.default_rng(0))
    critic_update(learner, batch, config.iql)
    # the same losses by hand on the critic as it was before the update
    out, kept = critic(batch.states), target(batch.states)
    target_q = torch.minimum(taken(kept.q1, batch.actions), taken(kept.q2, batch.actions))
    bellman = q_target(batch.rewards, critic(batch.next_states).v.detach(), batch.dones, gamma=config.iql.gamma)
    q_only = q_loss(taken(out.q1, batch.actions), taken(out.q2, batch.actions), bellman)
    v_only = value_loss(out.v, target_q, tau=config.iql.tau)
    encoder = list(critic.encoder.parameters())
    expected = torch.autograd.grad(q_only, encoder, retain_graph=True)
    both = torch.autograd.grad(q_only + v_only, encoder, retain_graph=True)
    got = [p.grad for p in learner.critic.encoder.parameters()]
    assert all(torch.allclose(g, e, atol=1e-7) for g, e in zip(got, expected))
    assert not all(torch.allclose(g, b, atol=1e-7) for g, b in zip(got, both))  # V's gradient would differ
    v_head = torch.autograd.grad(v_only, list(critic.v.parameters()))
    assert all(torch.allclose(p.grad, e) for p, e in zip(learner.critic.v.parameters(), v_head))
    # Polyak: the target moved by 0.005 of the way to the updated critic
    for moved, old, live in zip(learner.target.parameters(), target.parameters(), learner.critic.parameters()):
        assert torch.allclose(moved, old + 0.005 * (live - old), atol=1e-7)


def _parameters(path: Path) -> dict[str, torch.Tensor]:
    state, _ = read_checkpoint(path)
    return {f'{part}.{name}': value for part in ('actor', 'critic', 'target') for name, value in state[part].items()}


def test_resume_continues_exactly_where_the_run_stopped(tmp_path: Path) -> None:
    torch.set_num_threads(1)
    # BEV injection on, so the MMD term and the U-Net take part as well
    config = TrainConfig(steps=6, checkpoint_every=3, seed=5, validation=0.0,
                         network=NetworkConfig(width=16, gcn_layers=1, heads=2), iql=IqlConfig(batch=4))
    dataset = synthetic_set(10, seed=1)
    straight = train(dataset, output=tmp_path / 'straight', config=config)
    assert float(np.loadtxt(straight.log, delimiter=',', skiprows=1)[:, LOG_COLUMNS.index('mmd')].max()) > 0
    cut = tmp_path / 'cut'
    cut.mkdir()
    shutil.copy(tmp_path / 'straight' / 'checkpoint_3.pt', cut / 'model.pt')  # as if killed after step 3
    shutil.copy(straight.log, cut / 'losses.csv')  # holds steps 4-6 too: resume must drop them
    resumed = train(dataset, output=cut, config=config, resume=True)
    assert read_checkpoint(resumed.model)[1].step == 6
    expected, got = _parameters(straight.model), _parameters(resumed.model)
    assert expected.keys() == got.keys()
    assert all(torch.equal(expected[name], got[name]) for name in expected)
    assert resumed.log.read_text() == straight.log.read_text()
    initial = _parameters(tmp_path / 'straight' / 'checkpoint_3.pt')
    assert not all(torch.equal(initial[name], got[name]) for name in got)  # the resumed steps did change them


def test_resume_and_fresh_runs_refuse_what_does_not_fit(tmp_path: Path) -> None:
    config = TrainConfig(steps=2, checkpoint_every=2, validation=0.0, network=TINY, iql=IqlConfig(batch=4))
    dataset = synthetic_set(4, seed=2)
    train(dataset, output=tmp_path, config=config)
    with pytest.raises(ValueError, match='already holds a model'):
        train(dataset, output=tmp_path, config=config)
    with pytest.raises(CheckpointError, match='voronoi2d'):
        train(synthetic_set(4, seed=2, graph_kind='voronoi2d'), output=tmp_path, config=config, resume=True)
    with pytest.raises(CheckpointError, match='trained with'):
        train(dataset, output=tmp_path, config=config._replace(network=TINY._replace(width=8)), resume=True)
    with pytest.raises(CheckpointError, match='does not exist'):
        train(dataset, output=tmp_path / 'empty', config=config, resume=True)


def test_the_policy_file_holds_the_actor_alone_and_cannot_be_resumed(tmp_path: Path) -> None:
    config = TrainConfig(steps=2, checkpoint_every=2, validation=0.0, network=TINY, iql=IqlConfig(batch=4), mmd=False)
    dataset = synthetic_set(4, seed=3)
    result = train(dataset, output=tmp_path, config=config)
    policy = tmp_path / 'policy.pt'
    state, checkpoint = read_checkpoint(policy)
    assert not checkpoint.resumable and read_checkpoint(result.model)[1].resumable
    assert 'critic' not in state and not checkpoint.mmd and checkpoint.step == 2
    assert checkpoint.sources == dataset.stats.sources  # the training episodes' scene:seed
    assert policy.stat().st_size < result.model.stat().st_size / 3
    batch = collate([t.state for t in dataset])
    with torch.no_grad():
        same = [load_actor(path)[0](batch).logits for path in (policy, result.model)]
    assert torch.equal(same[0], same[1])
    shutil.copy(policy, result.model)
    with pytest.raises(CheckpointError, match='cannot be resumed'):
        train(dataset, output=tmp_path, config=config._replace(steps=4), resume=True)


def test_load_actor_refuses_missing_corrupt_and_foreign_files(tmp_path: Path) -> None:
    config = TrainConfig(steps=1, checkpoint_every=1, validation=0.0, network=TINY, iql=IqlConfig(batch=2))
    model = train(synthetic_set(2, seed=4), output=tmp_path / 'run', config=config).model
    with pytest.raises(CheckpointError, match='does not exist'):
        load_actor(tmp_path / 'nothing.pt')
    garbage = tmp_path / 'garbage.pt'
    garbage.write_bytes(b'not a checkpoint at all')
    with pytest.raises(CheckpointError, match='damaged'):
        load_actor(garbage)
    truncated = tmp_path / 'truncated.pt'
    truncated.write_bytes(model.read_bytes()[: model.stat().st_size // 2])
    with pytest.raises(CheckpointError, match='damaged'):
        load_actor(truncated)
    state, _ = read_checkpoint(model)
    for key, value, message in (('version', 99, 'format version 99'), ('feature_dim', 12, '12 node features')):
        foreign = tmp_path / f'{key}.pt'
        torch.save({**state, key: value}, foreign)
        with pytest.raises(CheckpointError, match=message):
            load_actor(foreign)
    torch.save({'weights': torch.zeros(3)}, tmp_path / 'other.pt')
    with pytest.raises(CheckpointError, match='not a checkpoint'):
        load_actor(tmp_path / 'other.pt')
    actor, checkpoint = load_actor(model)
    assert not actor.training and checkpoint.step == 1 and checkpoint.feature_dim == FEATURE_DIM


def test_asr_train_trains_and_reports_bad_input_in_one_sentence(tmp_path: Path, capsys) -> None:
    assert main([str(tmp_path / 'missing.npz'), '--output', str(tmp_path / 'model')]) == 2
    error = capsys.readouterr().err
    assert error.startswith('asr_train: ') and 'does not exist' in error and error.count('\n') == 1
    save_dataset(synthetic_set(4, seed=6), tmp_path / 'data.npz')
    args = [str(tmp_path / 'data.npz'), '--output', str(tmp_path / 'model'), '--steps', '2', '--batch', '4',
            '--width', '8', '--no-injection', '--device', 'cpu', '--checkpoint-every', '1', '--validation', '0']
    assert main(args) == 0
    assert f"Model: {tmp_path / 'model' / 'model.pt'}" in capsys.readouterr().out
    assert (tmp_path / 'model' / 'checkpoint_1.pt').is_file() and (tmp_path / 'model' / 'checkpoint_2.pt').is_file()
    (tmp_path / 'model' / 'model.pt').write_bytes(b'junk')
    assert main(args + ['--resume']) == 2
    error = capsys.readouterr().err
    assert error.startswith('asr_train: ') and 'damaged' in error and error.count('\n') == 1
