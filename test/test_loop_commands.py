"""The loop's commands on tiny episodes: headless runs, data collection, episode reports, evaluation tables,
bad input; collection and evaluation over DDS, which give what the headless workers give."""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from asr_experiments import collect_cli, evaluate_cli, headless_cli, report_cli
from asr_experiments.evaluation import EpisodeRow, table, write_tables
from asr_sim_bridge.sim.builtin_scenes import SeedFamily, family_of

sys.path.insert(0, str(Path(__file__).resolve().parent / 'support'))
from loop import COLLECTION, EVALUATION, positions, read_bag, run, run_into  # noqa: E402


@pytest.fixture(scope='module')
def collection(tmp_path_factory) -> Path:
    """Two training episodes collected by the headless workers."""
    return run_into(tmp_path_factory.mktemp('collection') / 'data', *COLLECTION)


@pytest.fixture(scope='module')
def evaluation(tmp_path_factory) -> Path:
    """Two methods on one test scene with two seeds, evaluated by the headless workers."""
    return run_into(tmp_path_factory.mktemp('evaluation') / 'eval', *EVALUATION, '--jobs', '2', '--threads', '1')


@pytest.mark.slow
def test_collection_writes_one_bag_per_training_episode_and_reports_them(collection: Path, tmp_path: Path) -> None:
    index = json.loads((collection / 'episodes.json').read_text())
    assert [e['bag'] for e in index] == ['episode_00000', 'episode_00001'] and [e['seed'] for e in index] == [0, 1]
    for entry in index:
        topics = read_bag(collection / entry['bag'])
        assert len(topics['/camera_pose']) == entry['frames'] <= 6
        assert len(topics['/decision_record']) == entry['decisions'] >= 1
        assert topics['/episode_status'][-1].episode_id == entry['bag']
        assert [r.episode_id for r in topics['/episode_result']] == [entry['bag']]
    again = run('asr_collect', '--episodes', '1', '--output', str(collection))
    assert again.returncode == 2 and 'already exists' in again.stderr  # nothing is overwritten
    (collection / 'progress.jsonl').rename(collection / 'kept.jsonl')  # as if the run had never logged episode 0
    try:
        again = run('asr_collect', '--episodes', '1', '--resume', '--output', str(collection))
    finally:
        (collection / 'kept.jsonl').rename(collection / 'progress.jsonl')
    assert again.returncode == 2 and 'already exists' in again.stderr  # a bag the run did not log is not its own

    report = run('asr_episode_report', str(collection / 'episode_00000'), '--output', str(tmp_path / 'r.png'))
    assert report.returncode == 0, report.stderr
    assert 'frames' in report.stdout and 'completeness at 5 cm' in report.stdout
    assert "frames' coverage" in report.stdout
    assert (tmp_path / 'r.png').read_bytes()[:4] == b'\x89PNG'


def dataset_arrays(bags: Path, output: Path) -> dict[str, np.ndarray]:
    result = run('asr_dataset', str(bags), '--output', str(output), '--no-progress')
    assert result.returncode == 0, result.stderr
    with np.load(output, allow_pickle=False) as data:
        return {name: data[name] for name in data.files}


@pytest.mark.slow
def test_a_dataset_only_collection_keeps_what_the_dataset_reads_and_gives_the_same_dataset(
        collection: Path, tmp_path: Path) -> None:
    lean = tmp_path / 'lean'
    result = run(*COLLECTION, '--dataset-only', '--output', str(lean))
    assert result.returncode == 0, result.stderr[-3000:]
    for bag in ('episode_00000', 'episode_00001'):
        assert set(read_bag(lean / bag)) == {'/graph', '/bev', '/decision_record', '/episode_status'}
        size = sum(f.stat().st_size for f in (lean / bag).iterdir())
        assert size < 0.5 * sum(f.stat().st_size for f in (collection / bag).iterdir())
    full, kept = dataset_arrays(collection, tmp_path / 'full.npz'), dataset_arrays(lean, tmp_path / 'lean.npz')
    assert full.keys() == kept.keys() and all(np.array_equal(full[k], kept[k]) for k in full)


@pytest.mark.parametrize(('argv', 'phrase'), [
    (['asr_headless', '--param', 'mapping:no_such:=1', '--no-bag'], "has no parameter 'no_such'"),
    (['asr_headless', '--policy', 'greedy', '--no-bag'], "Unknown policy 'greedy'"),
    (['asr_headless', '--scene', 'castle', '--no-bag'], "Unknown built-in scene 'castle'"),
    (['asr_evaluate', '--scenes', '0'], 'must be at least 1'),
    (['asr_evaluate', '--methods', 'greedy'], "unknown method 'greedy'"),
    (['asr_collect', '--episodes', '1', '--epsilon', '2', '--output', 'x'], '--epsilon within [0, 1]'),
    (['asr_collect', '--episodes', '1', '--over-dds', '--jobs', '2', '--output', 'x'], 'leave out --jobs'),
    (['asr_evaluate', '--over-dds', '--threads', '2'], 'leave out --jobs and --threads'),
    (['asr_collect', '--episodes', '1', '--jobs', '0', '--output', 'x'], '--jobs must be at least 1'),
    (['asr_evaluate', '--threads', '-1'], '--threads 0 or more'),
    (['asr_collect', '--episodes', '1', '--retries', '-1', '--output', 'x'], '--retries 0 or more'),
    (['asr_collect', '--episodes', '1', '--ray-address', 'auto', '--output', 'x'], '--ray-address is for --engine ray'),
    (['asr_evaluate', '--engine', 'ray', '--ray-address', 'auto', '--jobs', '2'], 'leave out --jobs with'),
    (['asr_collect', '--episodes', '1', '--over-dds', '--engine', 'ray', '--output', 'x'], 'neither --engine ray'),
    (['asr_collect', '--episodes', '1', '--over-dds', '--dataset-only', '--output', 'x'], 'leave out one of the two'),
    (['asr_evaluate', '--resume'], '--resume goes on with the evaluation in --output'),
    (['asr_evaluate', '--lpips-trunk', '/nonexistent/trunk.pth', '--lpips-heads', '/nonexistent/heads.pth'],
     "LPIPS weights '/nonexistent/trunk.pth' do not exist"),
    (['asr_episode_report', '/nonexistent/bag'], 'is not a bag folder'),
])
def test_bad_arguments_exit_2_with_one_sentence(argv: list[str], phrase: str, capsys) -> None:
    assert COMMANDS[argv[0]](argv[1:]) == 2  # each command's main, in this process: the same code as its executable
    error = capsys.readouterr().err
    assert phrase in error and len(error.strip().splitlines()) == 1, error


COMMANDS = {'asr_headless': headless_cli.main, 'asr_evaluate': evaluate_cli.main, 'asr_collect': collect_cli.main,
            'asr_episode_report': report_cli.main}


def test_the_installed_executables_give_the_same_sentence_and_exit_code() -> None:
    result = run('asr_evaluate', '--methods', 'greedy', timeout=120)
    assert result.returncode == 2 and "unknown method 'greedy'" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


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


@pytest.mark.slow
def test_an_evaluation_of_two_methods_on_one_scene_and_two_seeds_fills_its_tables(evaluation: Path) -> None:
    """asr_evaluate end to end: every episode is run, scored against the scene, and lands in the tables."""
    episodes = list(csv.DictReader((evaluation / 'episodes.csv').open()))
    assert sorted((e['method'], e['run_seed']) for e in episodes) == [
        ('activegs', '0'), ('activegs', '1'), ('random', '0'), ('random', '1')]
    for episode in episodes:
        assert episode['scene'] == 'two_room' and family_of(int(episode['scene_seed'])) is SeedFamily.VALIDATION
        assert 0 < int(episode['frames']) <= 6
        assert 0.0 < float(episode['completeness']) <= 1.0 and float(episode['psnr']) > 0
        assert episode['path_to_coverage'] == ''  # six frames do not see 0.9 of two rooms
        assert episode['coverage_at_frames'] == episode['coverage']  # an episode shorter than 200 frames: its last
    summary = list(csv.DictReader((evaluation / 'table.csv').open()))
    assert [(s['method'], s['episodes']) for s in summary] == [('activegs', '2'), ('random', '2')]  # as asked
    assert '| activegs |' in (evaluation / 'table.md').read_text()


@pytest.mark.slow
def test_a_collection_over_dds_gives_the_episodes_of_the_headless_workers(collection: Path, tmp_path: Path) -> None:
    """One launch, the second episode after a reset with other seeds: each episode as a fresh headless one."""
    folder = tmp_path / 'data'
    result = run(*COLLECTION, '--over-dds', '--output', str(folder), timeout=1200)
    assert result.returncode == 0, result.stderr[-2000:]
    assert 'Traceback' not in (folder / 'launch.log').read_text()
    index, headless = (json.loads((f / 'episodes.json').read_text()) for f in (folder, collection))
    assert [{k: v for k, v in e.items() if k != 'wall_seconds'} for e in index] == [
        {k: v for k, v in e.items() if k != 'wall_seconds'} for e in headless]
    for entry in index:
        episode = entry['bag']
        topics = read_bag(folder / episode)
        assert np.array_equal(positions(topics), positions(read_bag(collection / episode)))  # to the last bit
        assert {s.episode_id for s in topics['/episode_status']} == {episode}  # the launch's bag split by episode
        updates = topics['/map_updated']
        ids = [u.episode_id for u in updates]
        first_named = ids.index(episode)  # before the mapping node's first status, the first episode's have no id
        assert ids[first_named:] == [episode] * (len(ids) - first_named), ids
        assert set(ids[:first_named]) <= ({''} if episode == index[0]['bag'] else set()), ids
        assert updates[0].frames_integrated == 1  # a fresh map
        # Each cloud is stamped as a map update of its bag. Not one to one: when the next episode's first frame
        # reaches the mapping node before its status, the node integrates it into the old map and says so (an update
        # naming the old episode, which the split keeps there), then starts afresh; that update's clouds, which name
        # no episode, go by their stamp to the new episode.
        stamps = {(u.header.stamp.sec, u.header.stamp.nanosec) for u in updates}
        assert {(c.header.stamp.sec, c.header.stamp.nanosec) for c in topics['/occupancy']} <= stamps
        assert [r.step_id for r in topics['/decision_record']] == list(range(1, entry['decisions'] + 1))
        [outcome] = topics['/episode_result']
        assert outcome.map_saved and (folder / 'maps' / episode / 'map.ply').is_file()
    assert not (folder / 'launch_bag').exists()


@pytest.mark.slow
def test_an_evaluation_over_dds_gives_the_rows_of_the_headless_workers(evaluation: Path, tmp_path: Path) -> None:
    """A node graph per method; each row as the headless one (the map read back from its PLY file)."""
    result = run(*EVALUATION, '--over-dds', '--output', str(tmp_path / 'eval'), timeout=1200)
    assert result.returncode == 0, result.stderr[-2000:]
    rows, headless = (sorted(csv.DictReader((f / 'episodes.csv').open()), key=lambda r: (r['method'], r['run_seed']))
                      for f in (tmp_path / 'eval', evaluation))
    assert len(rows) == len(headless) == 4
    for dds, alone in zip(rows, headless):
        same = ('method', 'scene_seed', 'run_seed', 'frames', 'complete', 'path_length', 'episode_return', 'coverage',
                'completeness', 'path_to_coverage', 'coverage_at_frames')
        assert {k: dds[k] for k in same} == {k: alone[k] for k in same}
        for metric in ('psnr', 'ssim', 'depth_mae'):
            assert float(dds[metric]) == pytest.approx(float(alone[metric]), rel=1e-6, abs=1e-6), metric
    for method in ('activegs', 'random'):
        assert sorted(p.name for p in (tmp_path / 'eval' / 'over_dds' / method / 'maps').iterdir()) == [
            f'{method}_1000000_0', f'{method}_1000000_1']
