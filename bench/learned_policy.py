"""The learned policy's costs: one decision's inference (aim: at most 20 ms for a 300-node graph on 2 cores) and one
IQL training step (which sets how long 8000 steps take), on synthetic graphs of the given size.

    source scripts/env.sh && python bench/learned_policy.py --nodes 300 --candidates 60
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np
import torch

from asr_common.graph_layout import FEATURE_DIM, NodeType
from asr_policy.choice import Observation
from asr_policy.learned.dataset import Transition, TransitionSet
from asr_policy.learned.inference import LearnedPolicy
from asr_policy.learned.model_file import Checkpoint
from asr_policy.learned.network import Actor, NetworkConfig
from asr_policy.learned.training import TrainConfig, build_learner, update


def synthetic_observation(rng: np.random.Generator, *, nodes: int, candidates: int, bev: int):
    """A connected random graph (a chain plus chords) with ``candidates`` viewpoint nodes, a robot node and a BEV."""
    chain = np.stack([np.arange(nodes - 1), np.arange(1, nodes)], 1)
    chords = rng.integers(0, nodes, size=(nodes // 2, 2))
    edges = np.vstack([chain, chords[chords[:, 0] != chords[:, 1]]])
    types = np.full(nodes, NodeType.SKELETON)
    chosen = rng.choice(nodes - 1, candidates, replace=False)
    types[chosen] = NodeType.VIEWPOINT
    types[-1] = NodeType.ROBOT
    return Observation(positions=rng.uniform(0, 10, (nodes, 3)), features=rng.uniform(0, 1, (nodes, FEATURE_DIM)),
                       edges=edges, lengths=rng.uniform(0.3, 2.0, len(edges)), candidate_nodes=chosen,
                       exploration=rng.uniform(0, 1, candidates), exploitation=rng.uniform(0, 1, candidates),
                       visible_frontiers=rng.uniform(0, 1, candidates), robot_node=nodes - 1,
                       bev=rng.uniform(0, 1, (10, bev, bev)).astype(np.float32), types=types)


def inference_ms(args) -> dict[bool, float]:
    rng = np.random.default_rng(0)
    observation = synthetic_observation(rng, nodes=args.nodes, candidates=args.candidates, bev=128)
    times = {}
    for injection in (True, False):
        network = NetworkConfig(bev_injection=injection)
        untrained = Checkpoint(Path('untrained'), 0, network, 'skeleton3d', 10, mmd=True, resumable=False)
        policy = LearnedPolicy(Actor(network), untrained)
        runs = []
        for _ in range(args.runs + 5):
            start = time.perf_counter()
            policy.choose(observation, rng=rng)
            runs.append(time.perf_counter() - start)
        times[injection] = 1000 * float(np.median(runs[5:]))
    return times


def step_ms(args) -> dict[bool, float]:
    rng = np.random.default_rng(1)
    transitions = []
    for episode in range(4):
        states = [synthetic_observation(rng, nodes=args.train_nodes, candidates=args.train_candidates, bev=128)
                  for _ in range(9)]
        for step, (state, after) in enumerate(zip(states, states[1:])):
            transitions.append(Transition(state, int(rng.integers(len(state.candidate_nodes))), -1.0, 1.0, False,
                                          after, f'e{episode}', step))
    dataset = TransitionSet(transitions, graph_kind='skeleton3d')
    times = {}
    for injection in (True, False):
        config = TrainConfig(network=NetworkConfig(bev_injection=injection))
        learner = build_learner(config, device='cpu')
        generator = torch.Generator().manual_seed(0)
        runs = []
        for _ in range(args.steps + 2):
            batch = dataset.sample(args.batch, rng=rng)
            start = time.perf_counter()
            update(learner, batch, config=config, generator=generator, actor_lr=config.iql.lr)
            runs.append(time.perf_counter() - start)
        times[injection] = 1000 * float(np.median(runs[2:]))
    return times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--nodes', type=int, default=300, help='nodes of the inference graph')
    parser.add_argument('--candidates', type=int, default=60)
    parser.add_argument('--runs', type=int, default=50, help='inference runs (median reported)')
    parser.add_argument('--train-nodes', type=int, default=100, help='nodes of the training graphs')
    parser.add_argument('--train-candidates', type=int, default=30)
    parser.add_argument('--batch', type=int, default=32)
    parser.add_argument('--steps', type=int, default=10, help='IQL steps timed (median reported)')
    parser.add_argument('--threads', type=int, nargs='+', default=[1, 2])
    args = parser.parse_args()
    print(f'{len(os.sched_getaffinity(0))} cores, torch {torch.__version__}, CPU')
    for threads in args.threads:
        torch.set_num_threads(threads)
        inference = inference_ms(args)
        print(f'{threads} thread(s): inference on a {args.nodes}-node graph with {args.candidates} candidates: '
              f'{inference[True]:.1f} ms with BEV injection, {inference[False]:.1f} ms without (aim 20 ms)')
        steps = step_ms(args)
        print(f'{threads} thread(s): one IQL step, batch {args.batch} of {args.train_nodes}-node graphs: '
              f'{steps[True]:.0f} ms with BEV injection ({steps[True] * 8000 / 60000:.0f} min for 8000 steps), '
              f'{steps[False]:.0f} ms without ({steps[False] * 8000 / 60000:.0f} min); ratio '
              f'{steps[True] / steps[False]:.1f}x')


if __name__ == '__main__':
    main()
