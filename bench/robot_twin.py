"""The robot profile on the robot twin against the simulator's own ground-mode episode: completeness and PSNR.

For each scene and seed it runs, through asr_launch and over DDS, robot_twin.launch.yaml (the robot
profile against the twin: distorted 720P frames, TF, Nav2's action) with a drifting map -> odom and
without, and the simulator's own ground-mode episode (explore.launch.yaml, one frame per 0.3 m step)
with the same robot: the twin's 720P, a pinhole, the robot profile's level mount. On request also the
twin through a pinhole, the simulator through the twin's lens, the simulator with the lens's field
alone (pinhole frames, depth 0 where the lens sees nothing: what the lens costs apart from
rectification), and the simulator's default ground mode (its 64x64 sensor, a camera that
pitches). Every run saves its map (policy:map_directory) and asr_map_metrics scores it on the
scene's test views. It prints each run's completeness and PSNR, then
the paired differences over the seeds with their 95 % intervals: the twin's from the simulator's
(aim: completeness within 0.03, PSNR within 0.5 dB), and the lens's where both halves of a pair ran.

    source scripts/env.sh && python bench/robot_twin.py --scenes two_room apartment \\
        --seeds 1000002 1000003 1000004 1000005 --budget 40
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import NamedTuple

from asr_experiments.paired import mean_interval
from asr_experiments.twin_check import arrivals, bag_messages, base_goal_problems, tf_pose_errors
from asr_sim_bridge.twin.params import KINECT_720P_DISTORTION

LEVEL = ('sim_bridge:pitch_min:=0.0', 'sim_bridge:pitch_max:=0.0', 'skeleton:pitch_min:=0.0',
         'skeleton:pitch_max:=0.0')  # the robot profile's fixed, level mount (robot.yaml)
KINECT_720P = ('sim_bridge:camera_profile:=azure_kinect', 'sim_bridge:width:=0', 'sim_bridge:height:=0')
RUNS = {
    'simulator': ('explore.launch.yaml', 'mode:=ground', 'sim_bridge'),
    'twin': ('robot_twin.launch.yaml', '', 'robot_twin'),
    'twin, no drift': ('robot_twin.launch.yaml', '', 'robot_twin', 'robot_twin:drift:=false'),
    'twin, pinhole lens': ('robot_twin.launch.yaml', '', 'robot_twin', 'robot_twin:distortion:=[0.0]'),
    'simulator, 720P': ('explore.launch.yaml', 'mode:=ground', 'sim_bridge', *KINECT_720P, *LEVEL),
    'simulator, 720P distorted': ('explore.launch.yaml', 'mode:=ground', 'sim_bridge', *KINECT_720P, *LEVEL,
                                  'sim_bridge:distortion_model:=rational_polynomial',
                                  f'sim_bridge:distortion:={KINECT_720P_DISTORTION}'.replace(' ', '')),
    'simulator, 720P lens field': ('explore.launch.yaml', 'mode:=ground', 'sim_bridge', *KINECT_720P, *LEVEL,
                                   'sim_bridge:distortion_model:=rational_polynomial',
                                   f'sim_bridge:distortion:={KINECT_720P_DISTORTION}'.replace(' ', ''),
                                   'sim_bridge:lens_field_only:=true'),
}
DEFAULT_RUNS = ('twin', 'twin, no drift', 'simulator, 720P')
PAIRS = (('twin', 'simulator, 720P', 'completeness', 0.03), ('twin, no drift', 'simulator, 720P', 'completeness', 0.03),
         ('twin', 'simulator, 720P', 'psnr', 0.5), ('twin, no drift', 'simulator, 720P', 'psnr', 0.5),
         ('twin', 'twin, pinhole lens', 'psnr', 0.5), ('simulator, 720P distorted', 'simulator, 720P', 'psnr', 0.5),
         ('simulator, 720P distorted', 'simulator, 720P lens field', 'psnr', 0.5),
         ('simulator, 720P lens field', 'simulator, 720P', 'psnr', 0.5),
         ('simulator, 720P lens field', 'simulator, 720P', 'completeness', 0.03))


class Scored(NamedTuple):
    completeness: float
    psnr: float
    goals: str = ''  # the twin's: its base goals and how near the true camera came to each reached view


def goal_check(bag: Path) -> str:
    """What a twin episode's bag says of its goals, in words."""
    messages = bag_messages(bag)
    problems, reached = base_goal_problems(messages), arrivals(messages)
    worst = (max(a.metres for a in reached), max(a.radians for a in reached)) if reached else (0.0, 0.0)
    poses = tf_pose_errors(messages)
    return (f"{len(messages.get('/base_goal', []))} base goals ({len(problems)} not a base pose), "
            f'{len(reached)} reached: the camera at most {worst[0]:.3f} m and {worst[1]:.3f} rad from its view; '
            f'{poses.count} poses from TF: {1000 * poses.mean_m:.1f} mm and {poses.mean_rad:.4f} rad from the '
            f'truth on average, at most {1000 * poses.max_m:.1f} mm and {poses.max_rad:.3f} rad')


def run(kind: str, *, scene: str, seed: int, budget: int, folder: Path, size: int) -> Scored:
    """One episode of ``kind`` (a key of RUNS), its map saved in ``folder`` and scored."""
    launch, argument, source, *extra = RUNS[kind]
    budget_param = 'sim_bridge:frame_budget' if source == 'sim_bridge' else 'nav_monitor:frame_budget'
    args = ['asr_launch', 'asr_bringup', launch, 'profile:=reduced', *([argument] if argument else []),
            '--param', f'{source}:scene:={scene}', '--param', f'{source}:seed:={seed}',
            '--param', f'{budget_param}:={budget}', '--param', f'policy:map_directory:={folder / "map"}',
            '--param', f'episode_recorder:output:={folder / "bag"}',
            *[word for setting in extra for word in ('--param', setting)]]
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
    return Scored(float(metrics['completeness']), float(metrics['psnr']),
                  goal_check(folder / 'bag') if source == 'robot_twin' else '')


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--scenes', nargs='+', default=['two_room', 'apartment'])
    parser.add_argument('--seeds', type=int, nargs='+', default=[1000002, 1000003, 1000004, 1000005],
                        help="the scenes' seeds (default: four validation seeds)")
    parser.add_argument('--budget', type=int, default=40, help='keyframes (the simulator: frames) per episode')
    parser.add_argument('--size', type=int, default=128, help='test view size in pixels (default 128)')
    parser.add_argument('--runs', nargs='+', choices=list(RUNS), default=list(DEFAULT_RUNS), metavar='RUN',
                        help=f"which runs (default: {', '.join(DEFAULT_RUNS)}; all: {', '.join(RUNS)})")
    parser.add_argument('--out', type=Path, default=None, help='keep the runs here (default: a temporary folder)')
    args = parser.parse_args(argv)
    root = args.out or Path(tempfile.mkdtemp(prefix='robot_twin_bench_'))
    print(f'{len(args.scenes)} scenes, seeds {args.seeds}, budget {args.budget}, test views {args.size}x{args.size}; '
          f'runs in {root}')
    for scene in args.scenes:
        scored: dict[str, dict[int, Scored]] = {kind: {} for kind in args.runs}
        for seed in args.seeds:
            for kind in args.runs:
                folder = root / scene / str(seed) / kind.replace(', ', '_').replace(' ', '_')
                folder.mkdir(parents=True, exist_ok=True)
                got = scored[kind][seed] = run(kind, scene=scene, seed=seed, budget=args.budget, folder=folder,
                                               size=args.size)
                print(f'{scene:9s} {seed} {kind:26s} completeness {got.completeness:.3f}  PSNR {got.psnr:.2f} dB'
                      + (f'; {got.goals}' if got.goals else ''), flush=True)
        for kind, other, metric, aim in PAIRS:
            if kind in scored and other in scored:
                gaps = [getattr(scored[kind][seed], metric) - getattr(scored[other][seed], metric)
                        for seed in args.seeds]
                print(f'{scene:9s} {kind} - {other}: {metric} {mean_interval(gaps).text(3, signed=True)} '
                      f'over {len(gaps)} seeds (aim: within {aim})')
    return 0


if __name__ == '__main__':
    sys.exit(main())
