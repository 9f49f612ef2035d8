"""asr_dataset: the offline-RL dataset from recorded episode bags: each decision as a (state, action, reward,
next state, done) transition, all in one compact file for training."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from asr_common.cli import run_command
from asr_policy.learned.dataset import build_dataset, format_stats
from asr_policy.learned.dataset_file import save_dataset


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='asr_dataset', description=__doc__,
        epilog="A folder without metadata.yaml stands for the bags directly inside it (asr_collect's output). "
               'Decisions pair with graphs by step id; the last decision of an episode the frame budget cut, which '
               'has no next graph, is left out and counted. e.g. asr_dataset bags/dataset --output data/dataset.npz')
    parser.add_argument('bags', type=Path, nargs='+', metavar='BAG_OR_FOLDER',
                        help='episode bag folders, or folders of them')
    parser.add_argument('--output', type=Path, required=True, help='the dataset file to write (npz)')
    parser.add_argument('--no-progress', action='store_true', help='no progress bar')
    return parser


def build(args: argparse.Namespace) -> None:
    dataset = build_dataset(args.bags, progress=not args.no_progress)
    save_dataset(dataset, args.output)
    print(format_stats(dataset.stats))
    size = args.output.stat().st_size
    print(f'Dataset: {args.output} ({size / 2**20:.1f} MiB, {size / len(dataset) / 1024:.1f} KiB per transition)')


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    return run_command('asr_dataset', lambda: build(args))


if __name__ == '__main__':
    sys.exit(main())
