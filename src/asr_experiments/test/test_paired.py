"""Paired differences from the expert: Student's t intervals, pairing by episode, and the table and plot of them."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from asr_experiments.evaluation import EpisodeRow, table, write_tables
from asr_experiments.paired import mean_interval, paired_differences, plot_paired


def row(method: str, scene_seed: int, path: float, completeness: float) -> EpisodeRow:
    return EpisodeRow(method=method, scene='two_room', scene_seed=scene_seed, run_seed=0, frames=100, complete=True,
                      path_length=path, episode_return=100.0 - path, psnr=20.0, ssim=0.5, lpips=None, depth_mae=0.1,
                      coverage=0.95, completeness=completeness, decision_time=0.3, wall_seconds=30.0)


def test_the_interval_is_students_t_over_the_values() -> None:
    found = mean_interval([1.0, 2.0, 3.0])  # sd 1, t(0.975, 2) = 4.3027
    assert found.mean == pytest.approx(2.0) and found.half == pytest.approx(4.302653 / np.sqrt(3)) and found.count == 3
    assert mean_interval([5.0]).half == np.inf  # one value bounds nothing
    assert found.text(2) == '2.00 ± 2.48' and found.text(1, signed=True) == '+2.0 ± 2.5'
    with pytest.raises(ValueError):
        mean_interval([])


def test_differences_are_taken_episode_by_episode_so_the_spread_between_scenes_cancels() -> None:
    # Scenes of 20, 40 and 60 m: the learned method walks 2 m less on each, the spread between scenes is 20 m.
    rows = [row('activegs', s, path, 0.9) for s, path in ((1, 20.0), (2, 40.0), (3, 60.0))]
    rows += [row('learned', s, path - 2.0, 0.9 + 0.01 * s) for s, path in ((1, 20.0), (2, 40.0), (3, 60.0))]
    rows.append(row('learned', 4, 99.0, 0.5))  # a scene the expert did not run: no pair
    path = paired_differences(rows, method='learned', column='path_length')
    assert path.mean == pytest.approx(-2.0) and path.half == pytest.approx(0.0) and path.count == 3
    assert paired_differences(rows, method='learned', column='completeness').mean == pytest.approx(0.02)
    assert paired_differences(rows, method='activegs', column='path_length') is None
    assert paired_differences(rows, method='random', column='path_length') is None


def test_paths_to_a_coverage_pair_only_the_episodes_both_methods_reached_it_in() -> None:
    rows = [row('activegs', s, 40.0, 0.9)._replace(path_to_coverage=to) for s, to in ((1, 20.0), (2, 30.0), (3, None))]
    rows += [row('learned', s, 40.0, 0.9)._replace(path_to_coverage=to) for s, to in ((1, 17.0), (2, None), (3, 9.0))]
    found = paired_differences(rows, method='learned', column='path_to_coverage')
    assert found.mean == pytest.approx(-3.0) and found.count == 1  # scene 1 alone: scene 2 and 3 lack a value
    summary = {r['method']: r for r in table(rows)}
    assert summary['activegs']['coverage_reached'] == summary['learned']['coverage_reached'] == 2
    assert summary['learned']['path_to_coverage'] == pytest.approx(13.0)  # the mean over the episodes reaching it


def test_the_tables_and_the_plot_carry_each_methods_difference_from_the_expert(tmp_path: Path) -> None:
    rows = [row('activegs', s, 30.0 + s, 0.90) for s in (1, 2, 3)]
    rows += [row('random', s, 40.0 + 2 * s, 0.92) for s in (1, 2, 3)]
    _, table_csv, markdown = write_tables(rows, tmp_path)
    summary = {r['method']: r for r in csv.DictReader(table_csv.open())}
    assert summary['activegs']['path_difference'] == '' and summary['activegs']['completeness_difference'] == ''
    assert float(summary['random']['path_difference']) == pytest.approx(12.0)
    assert float(summary['random']['path_difference_ci95']) == pytest.approx(mean_interval([11.0, 12.0, 13.0]).half)
    assert float(summary['random']['completeness_difference']) == pytest.approx(0.02)
    text = markdown.read_text()
    assert text.splitlines()[0].endswith('| Len. - activegs (m) | Comp. - activegs | Len. to Cov. 0.9 - activegs (m) |')
    assert text.splitlines()[3].endswith('| +12.00 ± 2.48 | +0.020 ± 0.000 | — |')  # no episode reached 0.9
    plot = plot_paired(rows, tmp_path / 'paired.png')
    assert plot == tmp_path / 'paired.png' and plot.read_bytes().startswith(b'\x89PNG')
    assert plot_paired([r for r in rows if r.method == 'random'], tmp_path / 'none.png') is None
    assert not (tmp_path / 'none.png').exists()
