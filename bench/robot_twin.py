"""The robot profile on the robot twin against the simulator's own ground-mode episode: completeness and PSNR.

For each scene it runs, through asr_launch and over DDS, the simulator's own ground-mode episode
(explore.launch.yaml, one frame per 0.3 m step) and robot_twin.launch.yaml three ways: with a drifting
map -> odom, without drift, and with drift but an undistorted lens; then the simulator's episode at the
twin's 720P, once through a pinhole and once through the twin's lens, where only the lens differs. Every run
saves its map
(policy:map_directory) and asr_map_metrics scores it on the scene's test views at the sensor's size. It
prints each run's completeness and PSNR, then the twin's differences from the simulator's episode at the same
720P (aim: completeness within 0.03) and the distorted runs' from the undistorted ones (aim: PSNR within 0.5 dB).

    source scripts/env.sh && python bench/robot_twin.py --scenes two_room apartment --seed 1000002 --budget 40
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import NamedTuple

from asr_sim_bridge.twin.params import KINECT_720P_DISTORTION

RUNS = {
    'simulator': ('explore.launch.yaml', 'mode:=ground', 'sim_bridge'),
    'twin': ('robot_twin.launch.yaml', '', 'robot_twin'),
    'twin, no drift': ('robot_twin.launch.yaml', '', 'robot_twin', 'drift:=false'),
    'twin, pinhole lens': ('robot_twin.launch.yaml', '', 'robot_twin', 'distortion:=[0.0]'),
    'simulator, 720P': ('explore.launch.yaml', 'mode:=ground', 'sim_bridge', 'camera_profile:=azure_kinect',
                        'width:=0', 'height:=0'),
    'simulator, 720P distorted': ('explore.launch.yaml', 'mode:=ground', 'sim_bridge', 'camera_profile:=azure_kinect',
                                  'width:=0', 'height:=0', 'distortion_model:=rational_polynomial',
                                  f'distortion:={KINECT_720P_DISTORTION}'.replace(' ', '')),
}
PAIRS = (('twin', 'simulator, 720P', 'completeness', 0.03), ('twin, no drift', 'simulator, 720P', 'completeness', 0.03),
         ('twin', 'twin, pinhole lens', 'psnr', 0.5), ('simulator, 720P distorted', 'simulator, 720P', 'psnr', 0.5))


class Scored(NamedTuple):
    completeness: float
    psnr: float


def run(kind: str, *, scene: str, seed: int, budget: int, folder: Path, size: int) -> Scored:
    """One episode of ``kind`` (a key of RUNS), its map saved in ``folder`` and scored."""
    launch, argument, source, *extra = RUNS[kind]
    budget_param = 'sim_bridge:frame_budget' if source == 'sim_bridge' else 'nav_monitor:frame_budget'
    args = ['asr_launch', 'asr_bringup', launch, 'profile:=reduced', *([argument] if argument else []),
            '--param', f'{source}:scene:={scene}', '--param', f'{source}:seed:={seed}',
            '--param', f'{budget_param}:={budget}', '--param', f'policy:map_directory:={folder / "map"}',
            '--param', f'episode_recorder:output:={folder / "bag"}',
            *[word for setting in extra for word in ('--param', f'{source}:{setting}')]]
    if source == 'robot_twin':
        args += ['--param', 'robot_twin:real_time_factor:=0.0']
    episode = subprocess.run(args, capture_output=True, text=True)
    (folder / 'launch.log').write_text(episode.stdout + episode.stderr)
    if episode.returncode != 0:
        raise SystemExit(f'{kind} on {scene} {seed} failed (exit {episode.returncode}): see {folder / "launch.log"}')
    scores = folder / 'metrics.json'
    subprocess.run(['asr_map_metrics', str(folder / 'map' / 'map.ply'), '--scene', scene, '--seed', str(seed),
                    '--width', str(size), '--height', str(size), '--json', str(scores)], check=True,
                   capture_output=True)
    metrics = json.loads(scores.read_text())['metrics']
    return Scored(float(metrics['completeness']), float(metrics['psnr']))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--scenes', nargs='+', default=['two_room', 'apartment'])
    parser.add_argument('--seed', type=int, default=1000002, help='the scenes\' seed (default: a validation seed)')
    parser.add_argument('--budget', type=int, default=60, help='keyframes (the simulator: frames) per episode')
    parser.add_argument('--size', type=int, default=128, help='test view size in pixels (default 128)')
    parser.add_argument('--runs', nargs='+', choices=list(RUNS), default=list(RUNS), metavar='RUN',
                        help=f"which runs (default all: {', '.join(RUNS)})")
    parser.add_argument('--out', type=Path, default=None, help='keep the runs here (default: a temporary folder)')
    args = parser.parse_args(argv)
    root = args.out or Path(tempfile.mkdtemp(prefix='robot_twin_bench_'))
    print(f'{len(args.scenes)} scenes, seed {args.seed}, budget {args.budget}, test views {args.size}x{args.size}; '
          f'runs in {root}')
    for scene in args.scenes:
        scored = {}
        for kind in args.runs:
            folder = root / scene / kind.replace(', ', '_').replace(' ', '_')
            folder.mkdir(parents=True, exist_ok=True)
            scored[kind] = run(kind, scene=scene, seed=args.seed, budget=args.budget, folder=folder, size=args.size)
            got = scored[kind]
            print(f'{scene:9s} {kind:18s} completeness {got.completeness:.3f}  PSNR {got.psnr:.2f} dB', flush=True)
        for kind, other, metric, aim in PAIRS:
            if kind in scored and other in scored:
                gap = getattr(scored[kind], metric) - getattr(scored[other], metric)
                print(f'{scene:9s} {kind} - {other}: {metric} {gap:+.3f} (aim: within {aim})')
    return 0


if __name__ == '__main__':
    sys.exit(main())
