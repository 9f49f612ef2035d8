"""Table I's column groups: one evaluation per scene family, set side by side as the paper sets Replica and Gibson.

Each group is one ``asr_evaluate`` run (its own scenes and budget). The paper's columns (Len., PSNR,
SSIM, LPIPS, DMAE, Comp.) of every group go into one table, a row per method; what the paper leaves
out (completed episodes, frames, Tve, the coverage columns and the paired differences from the
expert with their 95 % intervals) follows per group.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping, Sequence
from pathlib import Path

from asr_experiments.evaluation import COLUMNS, HEADINGS, PAIRED, EpisodeRow, cell, table
from asr_experiments.paired import REFERENCE, paired_differences

PAPER_COLUMNS = ('path_length', 'psnr', 'ssim', 'lpips', 'depth_mae', 'completeness')
DETAIL_COLUMNS = ('episodes', 'complete', 'frames', 'decision_time', 'coverage_at_frames', 'coverage_reached',
                  'path_to_coverage', *(difference for difference, _ in PAIRED.values()))


def _cell(name: str, summary: Mapping | None) -> str:
    return '—' if summary is None else cell(name, summary[name], summary)


def _methods(groups: Mapping[str, Sequence[EpisodeRow]]) -> list[str]:
    return list(dict.fromkeys(row.method for rows in groups.values() for row in rows))


def markdown(groups: Mapping[str, Sequence[EpisodeRow]], *, notes: Mapping[str, str]) -> str:
    """The paper's columns of every group in one table, then each group's detail table under its note."""
    summaries = {group: {s['method']: s for s in table(list(rows))} for group, rows in groups.items()}
    methods = _methods(groups)
    head = ['Method', *(f'{group}: {HEADINGS[c]}' for group in groups for c in PAPER_COLUMNS)]
    lines = ['| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head)]
    for method in methods:
        cells = [_cell(c, summaries[group].get(method)) for group in groups for c in PAPER_COLUMNS]
        lines.append(f'| {method} | ' + ' | '.join(cells) + ' |')
    for group in groups:
        lines += ['', f'**{group}**: {notes[group]}', '',
                  '| Method | ' + ' | '.join(HEADINGS[c] for c in DETAIL_COLUMNS) + ' |',
                  '|' + '---|' * (len(DETAIL_COLUMNS) + 1)]
        lines += [f'| {method} | ' + ' | '.join(_cell(c, summaries[group].get(method)) for c in DETAIL_COLUMNS)
                  + ' |' for method in methods if method in summaries[group]]
    return '\n'.join(lines) + '\n'


def write_csv(groups: Mapping[str, Sequence[EpisodeRow]], path: Path) -> Path:
    """One line per group and method: every column of asr_evaluate's table.csv, the group first."""
    fields = ['group', *COLUMNS, *(c for pair in PAIRED.values() for c in pair)]
    with path.open('w', newline='') as handle:
        writer = csv.DictWriter(handle, fieldnames=fields)
        writer.writeheader()
        for group, rows in groups.items():
            writer.writerows({'group': group, **summary} for summary in table(list(rows)))
    return path


def plot(groups: Mapping[str, Sequence[EpisodeRow]], path: Path) -> Path | None:
    """A row of panels per group: each method's paired differences from the expert in path length,
    completeness and path to a coverage of 0.9, with their 95 % intervals; None without such a pair."""
    from matplotlib.figure import Figure  # noqa: PLC0415 - only the commands that plot load matplotlib

    columns = tuple(PAIRED)
    methods = [m for m in _methods(groups) if m != REFERENCE]
    if not methods:
        return None
    figure = Figure(figsize=(13, 0.8 + len(groups) * (0.9 + 0.4 * len(methods))), layout='constrained')
    panels = figure.subplots(len(groups), len(columns), squeeze=False, sharey='row')
    for axes, (group, rows) in zip(panels, groups.items()):
        for axis, column in zip(axes, columns):
            found = [(i, d) for i, m in enumerate(methods)
                     if (d := paired_differences(rows, method=m, column=column)) is not None]
            if found:
                axis.errorbar([d.mean for _, d in found], [i for i, _ in found],
                              xerr=[d.half if math.isfinite(d.half) else 0.0 for _, d in found],  # 1 pair: no bar
                              fmt='o', capsize=3)
            axis.axvline(0.0, color='grey', linewidth=0.8)
            axis.set_title(f'{group}: {HEADINGS[PAIRED[column][0]]}', fontsize='medium')
        axes[0].set_yticks(range(len(methods)), methods)
        axes[0].invert_yaxis()
    figure.suptitle(f'Paired differences from {REFERENCE}, mean and 95 % interval over the shared episodes')
    figure.savefig(path, dpi=110)
    return path
