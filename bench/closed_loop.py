"""Decision time per step (graph extraction, candidate scoring, selection) and headless episode wall time.

Runs closed-loop episodes in the headless runner with explore.launch.yaml's settings
(the main job's full profile: 512x512 frames, 128x128 surfel training with 3 Adam steps,
32x32 scoring) unless overridden, and prints the per-step split against the paper's 0.25 s per step
(on a GPU workstation) and the wall time per episode and per frame.

    source scripts/env.sh && python bench/closed_loop.py --scene apartment --budget 200
    python bench/closed_loop.py --scene two_room --param mapping:scoring_width:=16 --param mapping:scoring_height:=16
"""

from __future__ import annotations

import argparse
import os

import numpy as np

from asr_experiments.episode_bag import NoBag
from asr_experiments.headless import load_settings, run_episode

PAPER_DECISION_SECONDS = 0.25


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--scene', default='apartment')
    parser.add_argument('--seeds', type=int, nargs='+', default=[0])
    parser.add_argument('--budget', type=int, default=200)
    parser.add_argument('--policy', default='activegs')
    parser.add_argument('--param', action='append', default=[])
    args = parser.parse_args()
    print(f'{len(os.sched_getaffinity(0))} cores; scene {args.scene}, seeds {args.seeds}, budget {args.budget}, '
          f'policy {args.policy}, overrides {args.param or "none"}')
    graph, scoring, selection, mapping = [], [], [], []
    for seed in args.seeds:
        settings = load_settings([f'sim_bridge:scene:={args.scene}', f'sim_bridge:seed:={seed}',
                                  f'sim_bridge:frame_budget:={args.budget}', f'policy:policy:={args.policy}',
                                  *args.param])
        summary = run_episode(settings, sink=NoBag())
        t = summary.timings
        graph += t.graph
        scoring += t.scoring
        selection += t.selection
        mapping += t.mapping
        print(f'seed {seed}: {summary.frames} frames, {summary.steps} decisions, {summary.path_length:.1f} m, '
              f'{summary.wall_seconds:.1f} s wall ({summary.wall_seconds / summary.frames:.2f} s per frame); '
              f'{summary.ending}')
    total = np.add(np.add(graph, scoring), selection)
    for name, values in (('graph extraction', graph), ('candidate scoring', scoring), ('selection', selection),
                         ('decision total', total)):
        print(f'{name:18s} mean {np.mean(values):.3f} s  median {np.median(values):.3f} s  max {np.max(values):.3f} s')
    print(f'decision total / paper (0.25 s, GPU): {np.mean(total) / PAPER_DECISION_SECONDS:.1f}x')
    print(f'mapping per frame: mean {np.mean(mapping):.3f} s')


if __name__ == '__main__':
    main()
