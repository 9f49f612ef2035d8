"""Table I's two column groups: the paper's columns side by side, each group's details and paired differences."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from asr_experiments.evaluation import EpisodeRow
from asr_experiments.table_groups import PAPER_COLUMNS, markdown, plot, write_csv


def row(method: str, scene: str, scene_seed: int, path: float, completeness: float) -> EpisodeRow:
    return EpisodeRow(method=method, scene=scene, scene_seed=scene_seed, run_seed=0, frames=150, complete=True,
                      path_length=path, episode_return=100.0 - path, psnr=20.0, ssim=0.5, lpips=None, depth_mae=0.1,
                      coverage=0.95, completeness=completeness, decision_time=0.3, wall_seconds=30.0,
                      path_to_coverage=path / 2, coverage_at_frames=0.9)


@pytest.fixture
def groups() -> dict[str, list[EpisodeRow]]:
    small = [row('activegs', 'two_room', s, 30.0 + s, 0.90) for s in (1, 2, 3)]
    small += [row('learned', 'two_room', s, 28.0 + s, 0.91) for s in (1, 2, 3)]
    large = [row('activegs', 'apartment', s, 60.0 + 2 * s, 0.85) for s in (1, 2)]
    large += [row('learned', 'apartment', 1, 50.0, 0.86), row('learned', 'apartment', 2, 56.0, 0.83)]
    large += [row('random', 'apartment', s, 70.0, 0.80) for s in (1, 2)]  # a row only one group has
    return {'two_room': small, 'apartment': large}


def test_the_paper_columns_of_both_groups_share_one_row_per_method(groups) -> None:
    text = markdown(groups, notes={'two_room': 'small scenes', 'apartment': 'large scenes'})
    lines = text.splitlines()
    headings = ('Len. (m)', 'PSNR', 'SSIM', 'LPIPS', 'DMAE (m)', 'Comp.')
    cells = [f'{g}: {h}' for g in ('two_room', 'apartment') for h in headings]
    assert lines[0] == '| Method | ' + ' | '.join(cells) + ' |'
    learned = next(line for line in lines if line.startswith('| learned |'))
    assert learned.split(' | ')[1:4] == ['30.00', '20.00', '0.500']  # two_room: Len., PSNR, SSIM
    assert learned.split(' | ')[1 + len(PAPER_COLUMNS)] == '53.00'  # apartment: Len.
    random = next(line for line in lines if line.startswith('| random |'))
    assert random.split(' | ')[1:1 + len(PAPER_COLUMNS)] == ['—'] * len(PAPER_COLUMNS)  # not run on two_room


def test_each_group_lists_its_paired_differences_under_its_note(groups) -> None:
    text = markdown(groups, notes={'two_room': 'small scenes', 'apartment': 'large scenes'})
    detail = text[text.index('**apartment**: large scenes'):]
    learned = next(line for line in detail.splitlines() if line.startswith('| learned |'))
    # paired with the expert per scene: -12 and -8 m, completeness +0.01 and -0.02
    assert '-10.00 ± ' in learned and '-0.005 ± ' in learned
    assert '| random |' in detail and '| random |' not in text[text.index('**two_room**'):text.index('**apartment**')]


def test_the_csv_has_a_line_per_group_and_method_and_the_plot_a_row_per_group(groups, tmp_path: Path) -> None:
    with write_csv(groups, tmp_path / 'table1.csv').open(newline='') as handle:
        lines = list(csv.DictReader(handle))
    assert [(line['group'], line['method']) for line in lines] == [
        ('two_room', 'activegs'), ('two_room', 'learned'), ('apartment', 'activegs'), ('apartment', 'learned'),
        ('apartment', 'random')]
    assert float(lines[1]['path_difference']) == pytest.approx(-2.0)
    assert plot(groups, tmp_path / 'paired.png').stat().st_size > 0
    assert plot({'two_room': groups['two_room'][:3]}, tmp_path / 'none.png') is None  # the expert alone
