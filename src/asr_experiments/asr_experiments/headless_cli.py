"""asr_headless: one closed-loop episode in one process (no DDS), recorded as the node graph records it."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from asr_common.cli import run_command
from asr_common.errors import ConfigError
from asr_common.threads import limit_threads, resolve
from asr_experiments.coverage import Coverage, frames_coverage
from asr_experiments.episode_bag import EpisodeBag, NoBag
from asr_experiments.evaluation import BASELINE_OVERRIDES
from asr_experiments.headless import EpisodeSummary, Settings, episode_policy, load_settings, run_episode
from asr_experiments.settings import add_setting_arguments, with_setting_words
from asr_sim_bridge.scene_arguments import add_scene_arguments, mesh_overrides


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='asr_headless', description=__doc__,
        epilog="Settings are explore.launch.yaml's for sim_bridge, mapping, skeleton and policy; e.g. "
               'asr_headless --scene two_room --profile reduced --param mapping:iterations:=3 --output bags/two_room')
    add_scene_arguments(parser, default=None, scene_help='built-in scene or mesh file (sim_bridge:scene)')
    parser.add_argument('--seed', type=int, help='scene seed (sim_bridge:seed)')
    parser.add_argument('--policy', help='activegs, fisherrf, nearest_frontier, random or learned (policy:policy; '
                                         'learned runs the shipped model unless policy:checkpoint names another; '
                                         'fisherrf sets skeleton:information_gain)')
    parser.add_argument('--policy-seed', type=int, help="seed of the policy's random choices (policy:seed)")
    parser.add_argument('--budget', type=int, help='frame budget (sim_bridge:frame_budget)')
    add_setting_arguments(parser)
    parser.add_argument('--output', type=Path, help='bag folder to create (default: bags/headless_<time>)')
    parser.add_argument('--no-bag', action='store_true', help='record nothing (only the summary)')
    parser.add_argument('--json', type=Path, help='write the episode summary here')
    parser.add_argument('--threads', type=int, default=0,
                        help='torch, OpenMP and BLAS threads (default 0: every core; '
                             'give 1 when episodes run side by side)')
    return parser


def overrides_of(args: argparse.Namespace) -> list[str]:
    """The shorthand options as NODE:NAME:=VALUE overrides, before the explicit --param ones."""
    shorthands = [('sim_bridge:scene', args.scene), ('sim_bridge:seed', args.seed), ('policy:policy', args.policy),
                  ('policy:seed', args.policy_seed), ('sim_bridge:frame_budget', args.budget)]
    implied = list(BASELINE_OVERRIDES.get(args.policy, ()))  # what the policy needs of the other nodes
    return ([f'{name}:={value}' for name, value in shorthands if value is not None] + implied + mesh_overrides(args)
            + list(args.param))


def summary_dict(summary: EpisodeSummary, coverage: Coverage) -> dict:
    timings = {name: float(np.mean(values)) if values else 0.0 for name, values in summary.timings._asdict().items()}
    return {'episode_id': summary.episode_id, 'scene': summary.scene, 'seed': summary.seed, 'policy': summary.policy,
            'frames': summary.frames, 'path_length': summary.path_length, 'steps': summary.steps,
            'ending': summary.ending, 'complete': summary.terminal, 'wall_seconds': summary.wall_seconds,
            'mean_seconds': timings, 'coverage': coverage.final, 'frames_adding': coverage.adding_share(),
            'coverage_curve': coverage.curve.tolist(), 'trajectory': summary.trajectory.tolist()}


def describe(summary: EpisodeSummary, coverage: Coverage) -> str:
    t = {name: float(np.mean(v)) if v else 0.0 for name, v in summary.timings._asdict().items()}
    return (f"Episode '{summary.episode_id}' on {summary.scene} (seed {summary.seed}), policy {summary.policy}: "
            f'{summary.frames} frames, {summary.path_length:.2f} m, {summary.steps} decisions in '
            f'{summary.wall_seconds:.1f} s; {summary.ending}.\n'
            f"Frames' coverage: {coverage.final:.3f} of the observable surface "
            f'({100 * coverage.adding_share():.0f} % of the frames added new surface).\n'
            f"Per decision: graph {t['graph']:.3f} s, scoring {t['scoring']:.3f} s, selection {t['selection']:.4f} s; "
            f"mapping {t['mapping']:.3f} s per frame.")


def run(args: argparse.Namespace) -> EpisodeSummary:
    if args.threads < 0:
        raise ConfigError('--threads must be 0 (every core) or more.')
    limit_threads(resolve(args.threads))
    settings: Settings = load_settings(overrides_of(args))
    if args.json and not args.json.parent.is_dir():
        raise ConfigError(f'cannot write {args.json}: its folder does not exist.')
    policy = episode_policy(settings)  # a bad policy or model file is refused before a bag exists
    output = args.output or Path(time.strftime('bags/headless_%Y%m%d_%H%M%S'))
    sink = NoBag() if args.no_bag else EpisodeBag(output)
    bars: list[tqdm] = []  # opened with the first frame, once the scene and the policy are known to be good

    def on_frame(frames: int, budget: int) -> None:
        if not bars:
            bars.append(tqdm(total=budget, desc='frames', unit='frame'))
        bars[0].update(frames - bars[0].n)
    try:
        summary = run_episode(settings, sink=sink, on_frame=on_frame, policy=policy,
                              on_scene=lambda scene: print(*scene.notes, sep='\n', file=sys.stderr))
    finally:
        sink.close()
        for bar in bars:
            bar.close()
    coverage = frames_coverage(summary.world, summary.poses)
    print(describe(summary, coverage))
    if not args.no_bag:
        print(f'Bag: {output}')
    if summary.map_files:
        print(f"Map: {', '.join(str(f) for f in summary.map_files)}")
    if args.json:
        args.json.write_text(json.dumps(summary_dict(summary, coverage), indent=2) + '\n')
    return summary


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    return run_command('asr_headless', lambda: run(with_setting_words(args)))


if __name__ == '__main__':
    sys.exit(main())
