"""asr_episode_report: an episode bag's metrics, and a PNG report (BEV with graph, candidates, trajectory; curves)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from asr_common.cli import run_command
from asr_common.errors import BagError
from asr_experiments.report import completeness_curve, coverage_curve, episode_lines, plot_report, read_trace
from asr_sim_bridge.scene_arguments import add_bridge_params_argument, add_scene_arguments, mesh_options_of, scene_of
from asr_sim_bridge.sim.world import load_scene


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog='asr_episode_report', description=__doc__)
    parser.add_argument('bag', type=Path, help='episode bag folder')
    parser.add_argument('--output', type=Path, help='PNG to write (default: <bag>_report.png beside the bag)')
    parser.add_argument('--seed', type=int, help="scene seed (default: the bag's)")
    add_scene_arguments(parser, default=None, scene_help="scene for completeness (default: the bag's "
                                                         'episode_status); a mesh file takes the options the episode '
                                                         'ran with')
    add_bridge_params_argument(parser)
    parser.add_argument('--no-completeness', action='store_true',
                        help="leave out the completeness and frames' coverage curves (no scene needed)")
    return parser


def report(args: argparse.Namespace) -> None:
    if not args.bag.is_dir():
        raise BagError(f"'{args.bag}' is not a bag folder.")
    trace = read_trace(args.bag)
    curve = coverage = None
    if not args.no_completeness:
        name = scene_of(args, recorded=trace.status.scene)
        scene = load_scene(name, seed=trace.status.seed if args.seed is None else args.seed,
                           mesh=mesh_options_of(args))
        curve = completeness_curve(trace, scene)
        coverage = coverage_curve(trace, scene)
    output = args.output or args.bag.parent / f'{args.bag.name}_report.png'
    plot_report(trace, output, completeness=curve, coverage=coverage)
    print('\n'.join(episode_lines(trace, curve, coverage)))
    print(f'Report: {output}')


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    return run_command('asr_episode_report', lambda: report(args))


if __name__ == '__main__':
    sys.exit(main())
