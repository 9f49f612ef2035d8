"""Episodes per minute of asr_collect on the local engine and on Ray, side by side in one run.

The same episodes on each engine (apartment training scenes, the reduced setting: 64x64
frames, one Adam step, 16x16 scoring): ``--engine local --jobs 2`` (two worker processes
of one thread) and ``--engine ray --jobs 2`` (a local Ray instance of 2 CPUs, one task of
one CPU per episode). Each command is timed whole, from its start to its index, so Ray's
start-up and its shipping of each bag back to the driver count. Both engines must give
the same episodes; the bench says so, or which differ.

    source scripts/env.sh && python bench/scale_out.py
    python bench/scale_out.py --episodes 4 --scene two_room
"""

from __future__ import annotations

import argparse
import json
import subprocess
import tempfile
import time
from pathlib import Path

REDUCED = ['--profile', 'reduced']


def collect(engine: str, *, episodes: int, scene: str, budget: int, output: Path) -> float:
    """Run asr_collect on ``engine``; its wall time in seconds."""
    argv = ['asr_collect', '--episodes', str(episodes), '--scene', scene, '--budget', str(budget), '--engine', engine,
            '--jobs', '2', '--threads', '1', '--output', str(output), *REDUCED]
    start = time.monotonic()
    result = subprocess.run(argv, capture_output=True, text=True, check=False)
    wall = time.monotonic() - start
    if result.returncode != 0:
        raise SystemExit(f'{engine}: asr_collect failed: {result.stderr.strip().splitlines()[-1]}')
    return wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--episodes', type=int, default=8)
    parser.add_argument('--scene', default='apartment')
    parser.add_argument('--budget', type=int, default=200)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix='scale_out_') as scratch:
        walls, indexes = {}, {}
        for engine in ('local', 'ray'):
            output = Path(scratch) / engine
            walls[engine] = collect(engine, episodes=args.episodes, scene=args.scene, budget=args.budget,
                                    output=output)
            indexes[engine] = json.loads((output / 'episodes.json').read_text())
            print(f'{engine}: {args.episodes} episodes in {walls[engine]:.1f} s', flush=True)
    print(f'\n{args.episodes} {args.scene} episodes (reduced setting, budget {args.budget}), 2 workers of 1 thread:\n')
    print('| engine | wall | episodes/min | mean episode (its own wall) | vs local |')
    print('| --- | --- | --- | --- | --- |')
    for engine, wall in walls.items():
        mean = sum(e['wall_seconds'] for e in indexes[engine]) / len(indexes[engine])
        print(f'| {engine} | {wall:.1f} s | {60 * args.episodes / wall:.2f} | {mean:.1f} s | '
              f"{walls['local'] / wall:.2f}x |")
    overhead = (walls['ray'] - walls['local']) / args.episodes
    print(f"\nRay's cost per episode over the local engine: {overhead:+.2f} s (its start-up included)")
    same = [{k: v for k, v in e.items() if k != 'wall_seconds'} for e in indexes['local']] == [
        {k: v for k, v in e.items() if k != 'wall_seconds'} for e in indexes['ray']]
    print('the episodes are the same on both engines' if same else
          'THE EPISODES DIFFER between the engines: ' + ', '.join(
              a['bag'] for a, b in zip(indexes['local'], indexes['ray']) if a['frames'] != b['frames'] or
              a['return'] != b['return']))


if __name__ == '__main__':
    main()
