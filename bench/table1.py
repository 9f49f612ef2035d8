"""Table I: every method on the test scenes of two families, the paper's two column groups.

The two_room group stands for the paper's Replica (small scenes, a 200-frame budget), the apartment
group for Gibson (larger scenes, --apartment-budget frames, at which the expert completes most
episodes; the coverage after 200 frames stands beside it). Each group is one asr_evaluate run in
OUTPUT/<group> (the same episodes for every method; --resume goes on with a stopped one). Writes
OUTPUT/table1.md (the paper's columns of both groups in one table, then each group's details with
the paired differences from the expert and their 95 % intervals), OUTPUT/table1.csv and
OUTPUT/table1_paired.png.

    source scripts/env.sh && python bench/table1.py --scenes 10 --seeds 3 --output results/table1
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import NamedTuple

from asr_common.cli import run_command
from asr_experiments import evaluate_cli
from asr_experiments.evaluation import read_episodes
from asr_experiments.table_groups import markdown, plot, write_csv

TABLE_METHODS = ('activegs', 'fisherrf', 'learned', 'learned_no_injection', 'learned_no_topology', 'learned_no_mmd',
                 'random', 'nearest_frontier')


class Group(NamedTuple):
    scene: str  # the built-in family, and the group's name
    budget: int


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog='table1.py', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--methods', nargs='+', default=list(TABLE_METHODS), help='the rows (default: all eight)')
    parser.add_argument('--scenes', type=int, default=10, help='test scenes per group (default 10)')
    parser.add_argument('--seeds', type=int, default=3, help='run seeds per scene (default 3)')
    parser.add_argument('--two-room-budget', type=int, default=200, help='frames per two_room episode (default 200)')
    parser.add_argument('--apartment-budget', type=int, default=400,
                        help='frames per apartment episode (default 400, within which the expert completes 8 of '
                             '10 validation apartments)')
    parser.add_argument('--groups', nargs='+', choices=('two_room', 'apartment'), default=['two_room', 'apartment'])
    parser.add_argument('--views', type=int, default=10, help='test views per map (default 10)')
    parser.add_argument('--checkpoints', type=Path, help="the learned methods' model files (default: the shipped)")
    parser.add_argument('--jobs', type=int, default=2)
    parser.add_argument('--threads', type=int, default=1)
    parser.add_argument('--profile', default='reduced', help='the node set\'s profile (default reduced)')
    parser.add_argument('--lpips-trunk', type=Path, help='AlexNet trunk weights (LPIPS is left out without them)')
    parser.add_argument('--lpips-heads', type=Path, help='LPIPS linear heads weights')
    parser.add_argument('--validation', action='store_true',
                        help="the families' validation scenes instead of Table I's test scenes (a trial run)")
    parser.add_argument('--resume', action='store_true', help='go on with the groups in --output')
    parser.add_argument('--replot', action='store_true', help="run nothing: the tables and plot of the groups' "
                                                              'episodes.csv again')
    parser.add_argument('--output', type=Path, default=Path('results/table1'))
    return parser


def family_of(args: argparse.Namespace) -> str:
    return 'validation' if args.validation else 'test'


def run_group(args: argparse.Namespace, group: Group) -> None:
    folder = args.output / group.scene
    argv = ['--methods', *args.methods, '--scene', group.scene, '--scenes', str(args.scenes), '--seeds',
            str(args.seeds), '--budget', str(group.budget), '--views', str(args.views), '--jobs', str(args.jobs),
            '--threads', str(args.threads), '--profile', args.profile, '--output', str(folder)]
    argv += ['--checkpoints', str(args.checkpoints)] if args.checkpoints else []
    argv += ['--family', 'validation'] if args.validation else []
    argv += ['--lpips-trunk', str(args.lpips_trunk)] if args.lpips_trunk else []
    argv += ['--lpips-heads', str(args.lpips_heads)] if args.lpips_heads else []
    argv += ['--resume'] if args.resume and (folder / 'progress.jsonl').is_file() else []
    started = time.monotonic()
    print(f'{group.scene}: {len(args.methods)} methods x {args.scenes} {family_of(args)} scenes x {args.seeds} seeds, '
          f'{group.budget}-frame budget', flush=True)
    evaluate_cli.evaluate(evaluate_cli.arguments(argv))
    print(f'{group.scene}: {time.monotonic() - started:.0f} s', flush=True)


def table1(args: argparse.Namespace) -> None:
    budgets = {'two_room': args.two_room_budget, 'apartment': args.apartment_budget}
    groups = [Group(name, budgets[name]) for name in args.groups]
    if not args.replot:
        for group in groups:
            run_group(args, group)
    rows = {g.scene: read_episodes(args.output / g.scene / 'episodes.csv') for g in groups}
    notes = {g.scene: f'{args.scenes} {family_of(args)} scenes x {args.seeds} run seeds, a {g.budget}-frame budget'
             for g in groups}
    (args.output / 'table1.md').write_text(markdown(rows, notes=notes))
    write_csv(rows, args.output / 'table1.csv')
    figure = plot(rows, args.output / 'table1_paired.png')
    print((args.output / 'table1.md').read_text(), end='')
    print(f"Table I: {args.output / 'table1.md'}, {args.output / 'table1.csv'}" + (f', {figure}' if figure else ''))


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    return run_command('table1.py', lambda: table1(args))


if __name__ == '__main__':
    sys.exit(main())
