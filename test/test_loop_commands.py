"""The loop's commands on tiny episodes: headless runs, data collection, episode reports, evaluation tables,
bad input."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest

from asr_policy.evaluation import EpisodeRow, table, write_tables

sys.path.insert(0, str(Path(__file__).resolve().parent / 'support'))
from loop import SMALL, read_bag  # noqa: E402

TINY = [word for override in [*SMALL, 'sim_bridge:width:=32', 'sim_bridge:height:=32']
        for word in ('--param', override)]


def run(*argv: str, timeout: int = 600) -> subprocess.CompletedProcess:
    return subprocess.run(list(argv), capture_output=True, text=True, timeout=timeout, check=False)


def test_collection_writes_one_bag_per_training_episode_and_reports_them(tmp_path: Path) -> None:
    result = run('asr_collect', '--episodes', '2', '--scene', 'two_room', '--budget', '6', *TINY,
                 '--output', str(tmp_path / 'data'))
    assert result.returncode == 0, result.stderr[-2000:]
    index = json.loads((tmp_path / 'data' / 'episodes.json').read_text())
    assert [e['bag'] for e in index] == ['episode_00000', 'episode_00001'] and [e['seed'] for e in index] == [0, 1]
    for entry in index:
        topics = read_bag(tmp_path / 'data' / entry['bag'])
        assert len(topics['/camera_pose']) == entry['frames'] <= 6
        assert len(topics['/decision_record']) == entry['decisions'] >= 1
        assert topics['/episode_status'][-1].episode_id == entry['bag']
    again = run('asr_collect', '--episodes', '1', '--output', str(tmp_path / 'data'))
    assert again.returncode == 2 and 'already exists' in again.stderr  # nothing is overwritten

    report = run('asr_episode_report', str(tmp_path / 'data' / 'episode_00000'), '--output', str(tmp_path / 'r.png'))
    assert report.returncode == 0, report.stderr
    assert 'frames' in report.stdout and 'completeness at 5 cm' in report.stdout
    assert "frames' coverage" in report.stdout
    assert (tmp_path / 'r.png').read_bytes()[:4] == b'\x89PNG'


@pytest.mark.parametrize(('argv', 'phrase'), [
    (['asr_headless', '--param', 'mapping:no_such:=1', '--no-bag'], "has no parameter 'no_such'"),
    (['asr_headless', '--policy', 'greedy', '--no-bag'], "Unknown policy 'greedy'"),
    (['asr_headless', '--scene', 'castle', '--no-bag'], "Unknown built-in scene 'castle'"),
    (['asr_evaluate', '--scenes', '0'], 'must be at least 1'),
    (['asr_evaluate', '--methods', 'greedy'], "unknown method 'greedy'"),
    (['asr_collect', '--episodes', '1', '--epsilon', '2', '--output', 'x'], '--epsilon within [0, 1]'),
    (['asr_episode_report', '/nonexistent/bag'], 'is not a bag folder'),
])
def test_bad_arguments_exit_2_with_one_sentence(argv: list[str], phrase: str) -> None:
    result = run(*argv, timeout=120)
    assert result.returncode == 2 and phrase in result.stderr and len(result.stderr.strip().splitlines()) == 1


def test_a_bag_that_is_not_an_episode_gets_a_clear_error(tmp_path: Path) -> None:
    (tmp_path / 'bag').mkdir()
    (tmp_path / 'bag' / 'metadata.yaml').write_text('not: a bag\n')
    result = run('asr_episode_report', str(tmp_path / 'bag'))
    assert result.returncode == 2 and 'Cannot read the episode bag' in result.stderr


def row(method: str, completeness: float, lpips: float | None = None) -> EpisodeRow:
    return EpisodeRow(method=method, scene='two_room', scene_seed=1_000_000, run_seed=0, frames=100, complete=True,
                      path_length=10.0, episode_return=90.0, psnr=20.0, ssim=0.5, lpips=lpips, depth_mae=0.2,
                      coverage=completeness + 0.1,
                      completeness=completeness,
                      decision_time=1.0, wall_seconds=60.0)


def test_the_table_has_one_row_per_method_with_the_means(tmp_path: Path) -> None:
    rows = [row('activegs', 0.8), row('activegs', 0.6), row('random', 0.4, lpips=0.3)]
    summary = table(rows)
    assert [r['method'] for r in summary] == ['activegs', 'random']
    assert summary[0]['completeness'] == pytest.approx(0.7) and summary[0]['lpips'] is None
    assert summary[1]['lpips'] == pytest.approx(0.3) and summary[0]['episodes'] == 2
    episodes, table_csv, markdown = write_tables(rows, tmp_path)
    assert len(list(csv.reader(episodes.open()))) == 4
    text = markdown.read_text()
    assert '| Method |' in text and '| activegs | 2 | 2 |' in text and '—' in text  # LPIPS not computed
    first = next(csv.DictReader(table_csv.open()))
    assert first['completeness'] == '0.7' and float(first['coverage']) == pytest.approx(0.8)


def test_an_evaluation_of_two_methods_on_one_scene_and_two_seeds_fills_its_tables(tmp_path: Path) -> None:
    """asr_evaluate end to end: every episode is run, scored against the scene, and lands in the tables."""
    result = run('asr_evaluate', '--methods', 'activegs', 'random', '--scene', 'two_room', '--scenes', '1',
                 '--seeds', '2', '--budget', '6', '--views', '2', '--jobs', '2', '--threads', '1', *TINY,
                 '--output', str(tmp_path / 'eval'))
    assert result.returncode == 0, result.stderr[-2000:]
    episodes = list(csv.DictReader((tmp_path / 'eval' / 'episodes.csv').open()))
    assert sorted((e['method'], e['run_seed']) for e in episodes) == [
        ('activegs', '0'), ('activegs', '1'), ('random', '0'), ('random', '1')]
    for episode in episodes:
        assert episode['scene'] == 'two_room' and int(episode['scene_seed']) >= 1_000_000
        assert 0 < int(episode['frames']) <= 6
        assert 0.0 < float(episode['completeness']) <= 1.0 and float(episode['psnr']) > 0
    summary = list(csv.DictReader((tmp_path / 'eval' / 'table.csv').open()))
    assert [(s['method'], s['episodes']) for s in summary] == [('activegs', '2'), ('random', '2')]  # as asked
    assert '| activegs |' in (tmp_path / 'eval' / 'table.md').read_text()
