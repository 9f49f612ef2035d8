"""95 % confidence intervals of an evaluation: each method's means, and its paired differences from a reference.

Reads the ``episodes.csv`` that ``asr_evaluate`` writes. The interval of a mean is Student's t over the
episodes; a method's difference from the reference (by default the expert) is taken episode by episode,
on the same scene and run seed, so that the spread between scenes cancels.

    source scripts/env.sh && python bench/intervals.py results/table1/episodes.csv
    python bench/intervals.py results/table1/episodes.csv --reference activegs --columns path_length completeness
"""

from __future__ import annotations

import argparse
import csv
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np
from scipy import stats

COLUMNS = ('frames', 'path_length', 'completeness', 'psnr', 'depth_mae')


class Interval(NamedTuple):
    """A mean and the half-width of its 95 % interval."""

    mean: float
    half: float

    def text(self, digits: int, *, signed: bool = False) -> str:
        return f'{self.mean:{"+" if signed else ""}.{digits}f} ± {self.half:.{digits}f}'


def mean_interval(values: Sequence[float]) -> Interval:
    """The mean of ``values`` with Student's t 95 % half-width (0 for a single value)."""
    data = np.asarray(values, dtype=float)
    if data.size < 2:
        return Interval(float(data.mean()) if data.size else float('nan'), 0.0)
    half = stats.t.ppf(0.975, data.size - 1) * data.std(ddof=1) / np.sqrt(data.size)
    return Interval(float(data.mean()), float(half))


def read_episodes(path: Path) -> dict[str, dict[tuple[str, str], dict[str, str]]]:
    """method -> (scene seed, run seed) -> the row."""
    try:
        with path.open(newline='') as handle:
            rows = list(csv.DictReader(handle))
    except OSError as exc:
        raise SystemExit(f"Cannot read '{path}': {exc.strerror}.") from None
    if not rows or not {'method', 'scene_seed', 'run_seed'} <= set(rows[0]):
        raise SystemExit(f"'{path}' is not an asr_evaluate episodes.csv.")
    methods: dict[str, dict[tuple[str, str], dict[str, str]]] = {}
    for row in rows:
        methods.setdefault(row['method'], {})[(row['scene_seed'], row['run_seed'])] = row
    return methods


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('episodes', type=Path, help="asr_evaluate's episodes.csv")
    parser.add_argument('--reference', default='activegs', help='the method the others are paired with')
    parser.add_argument('--columns', nargs='+', default=list(COLUMNS), choices=COLUMNS)
    args = parser.parse_args(argv)
    methods = read_episodes(args.episodes)
    if args.reference not in methods:
        raise SystemExit(f"'{args.episodes}' has no method '{args.reference}' (it has {', '.join(methods)}).")
    reference = methods[args.reference]
    digits = {'frames': 1, 'path_length': 2, 'psnr': 2}
    print('| method | ' + ' | '.join(f'{c}, mean | {c}, minus {args.reference}' for c in args.columns) + ' |')
    print('| --- |' + ' --- | --- |' * len(args.columns))
    for method, rows in methods.items():
        shared = sorted(set(rows) & set(reference))
        cells = []
        for column in args.columns:
            places = digits.get(column, 3)
            cells.append(mean_interval([float(rows[k][column]) for k in rows]).text(places))
            pairs = [float(rows[k][column]) - float(reference[k][column]) for k in shared]
            cells.append('' if method == args.reference else mean_interval(pairs).text(places, signed=True))
        print(f'| {method} ({len(rows)}) | ' + ' | '.join(cells) + ' |')
    return 0


if __name__ == '__main__':
    sys.exit(main())
