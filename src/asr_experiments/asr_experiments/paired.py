"""Each method against a reference on the same episodes: paired differences with 95 % confidence intervals.

A method's difference from the reference (the expert) is taken episode by episode, on the same scene and
run seed, so that the spread between scenes, which is larger than most differences between methods,
cancels. The interval is Student's t over the pairs.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np
from scipy import stats

REFERENCE = 'activegs'  # the expert
PAIRED_COLUMNS = ('path_length', 'completeness')


class Interval(NamedTuple):
    """A mean, the half-width of its 95 % interval and how many values it is of."""

    mean: float
    half: float
    count: int

    def text(self, digits: int, *, signed: bool = False) -> str:
        """``1.72 ± 5.47``, or ``+1.72 ± 5.47`` for a difference."""
        return f'{self.mean:{"+" if signed else ""}.{digits}f} ± {self.half:.{digits}f}'


def mean_interval(values: Sequence[float]) -> Interval:
    """The mean of ``values`` with the half-width of its Student's t 95 % interval (inf for one value)."""
    data = np.asarray(values, dtype=float)
    if data.size == 0:
        raise ValueError('An interval needs at least one value.')
    if data.size == 1:
        return Interval(float(data[0]), float('inf'), 1)
    half = float(stats.t.ppf(0.975, data.size - 1) * data.std(ddof=1) / np.sqrt(data.size))
    return Interval(float(data.mean()), half, int(data.size))


def paired_differences(rows: Iterable, *, method: str, column: str, reference: str = REFERENCE) -> Interval | None:
    """``method``'s mean difference from ``reference`` in ``column`` over the episodes both ran (and both have a
    value in, for a column that may be None); None without one."""
    rows = list(rows)
    theirs = {(r.scene, r.scene_seed, r.run_seed): getattr(r, column) for r in rows
              if r.method == reference and getattr(r, column) is not None}
    pairs = [getattr(r, column) - theirs[key] for r in rows if r.method == method and getattr(r, column) is not None
             and (key := (r.scene, r.scene_seed, r.run_seed)) in theirs]
    return mean_interval(pairs) if pairs and method != reference else None


def plot_paired(rows: Sequence, path: Path, *, reference: str = REFERENCE) -> Path | None:
    """Each method's paired differences (path length, completeness) as a point with its interval; None when no
    method has an episode in common with ``reference``."""
    from matplotlib.figure import Figure  # noqa: PLC0415 - only the commands that plot load matplotlib

    methods = [m for m in dict.fromkeys(r.method for r in rows) if m != reference]
    found = {m: [paired_differences(rows, method=m, column=c, reference=reference) for c in PAIRED_COLUMNS]
             for m in methods}
    found = {m: d for m, d in found.items() if all(d)}
    if not found:
        return None
    figure = Figure(figsize=(9, 1.2 + 0.45 * len(found)), layout='constrained')
    axes = figure.subplots(1, len(PAIRED_COLUMNS), sharey=True)
    labels = list(found)
    for index, (axis, column) in enumerate(zip(axes, PAIRED_COLUMNS)):
        means = [found[m][index].mean for m in labels]
        halves = [min(found[m][index].half, 1e9) for m in labels]
        axis.errorbar(means, range(len(labels)), xerr=halves, fmt='o', capsize=3)
        axis.axvline(0.0, color='grey', linewidth=0.8)
        axis.set_xlabel(f"{column.replace('_', ' ')} minus {reference}'s" + (' (m)' if column == 'path_length' else ''))
    axes[0].set_yticks(range(len(labels)), labels)
    axes[0].invert_yaxis()
    figure.suptitle(f'Paired differences from {reference}, mean and 95 % interval over the shared episodes')
    figure.savefig(path, dpi=120)
    return path
