"""asr_collect and asr_evaluate as Ray tasks (a local Ray instance of 2 CPUs on loopback, started and stopped by
the command) give the episodes of the local workers; a run stopped by Ctrl-C keeps every episode that ended, and
the same command with --resume runs only the rest, on either engine."""

from __future__ import annotations

import csv
import json
import re
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent / 'support'))
from loop import COLLECTION, EVALUATION, positions, read_bag, run, run_into  # noqa: E402

pytestmark = pytest.mark.slow
TIMES = ('wall_seconds', 'decision_time')


def without_times(lines: list[dict]) -> list[dict]:
    return [{k: v for k, v in line.items() if k not in TIMES} for line in lines]


def index_of(folder: Path) -> list[dict]:
    return json.loads((folder / 'episodes.json').read_text())


def rows_of(folder: Path) -> list[dict]:
    return without_times(list(csv.DictReader((folder / 'episodes.csv').open())))


def summary_of(folder: Path) -> list[dict]:
    return without_times(list(csv.DictReader((folder / 'table.csv').open())))


@pytest.fixture(scope='module')
def local_collection(tmp_path_factory) -> Path:
    return run_into(tmp_path_factory.mktemp('local') / 'data', *COLLECTION, '--episodes', '3', '--jobs', '2',
                    '--threads', '1')


@pytest.fixture(scope='module')
def local_evaluation(tmp_path_factory) -> Path:
    return run_into(tmp_path_factory.mktemp('local') / 'eval', *EVALUATION, '--jobs', '2', '--threads', '1')


def interrupted(argv: list[str], *, ended: str) -> tuple[int, str]:
    """Run ``argv`` and send it Ctrl-C once its first episode has ended (its line ``ended`` on stdout)."""
    # Ctrl-C's default action, also where the suite itself was started in the background (which ignores SIGINT, and
    # a Python started so never raises KeyboardInterrupt)
    process = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        for line in process.stdout:
            if re.match(ended, line):
                process.send_signal(signal.SIGINT)
                break
        _, stderr = process.communicate(timeout=300)
    finally:
        process.kill()
    return process.returncode, stderr


def test_an_interrupted_collection_keeps_its_bags_and_resume_on_ray_runs_only_the_rest_as_the_local_workers_do(
        local_collection: Path, tmp_path: Path) -> None:
    folder = tmp_path / 'data'
    argv = [*COLLECTION, '--episodes', '3', '--jobs', '2', '--threads', '1', '--output', str(folder)]
    code, stderr = interrupted(argv, ended=r'episode_\d+: \d+ frames')
    assert code == 130 and 'with --resume runs the rest' in stderr, stderr[-2000:]
    kept = [json.loads(line)['id'] for line in (folder / 'progress.jsonl').read_text().splitlines()]
    assert 1 <= len(kept) < 3
    assert sorted(p.name for p in folder.glob('episode_*')) == sorted(kept)  # only whole bags in the output
    before = {name: (folder / name / 'metadata.yaml').stat().st_mtime_ns for name in kept}

    again = run(*argv[:-4], '--engine', 'ray', '--jobs', '2', '--resume', '--output', str(folder))
    assert again.returncode == 0, again.stderr[-2000:]
    assert f'{3 - len(kept)} episodes on a local Ray instance of 2 CPUs of 1 threads' in again.stdout
    assert f'({len(kept)} done already)' in again.stdout
    assert without_times(index_of(folder)) == without_times(index_of(local_collection))
    assert {name: (folder / name / 'metadata.yaml').stat().st_mtime_ns for name in kept} == before  # untouched
    for entry in index_of(folder):  # each bag, of the local workers or shipped back from its Ray worker, whole
        bag, local_bag = read_bag(folder / entry['bag']), read_bag(local_collection / entry['bag'])
        assert np.array_equal(positions(bag), positions(local_bag))  # to the last bit
        assert len(bag['/decision_record']) == entry['decisions']
    assert not (folder / '.partial').exists()


def test_an_interrupted_evaluation_on_ray_resumes_on_the_local_workers_with_their_rows(
        local_evaluation: Path, tmp_path: Path) -> None:
    folder = tmp_path / 'eval'
    argv = [*EVALUATION, '--engine', 'ray', '--jobs', '2', '--output', str(folder)]
    code, stderr = interrupted(argv, ended=r'\w+_\d+_\d: \d+ frames')
    assert code == 130 and '--resume' in stderr, stderr[-2000:]
    kept = (folder / 'progress.jsonl').read_text().splitlines()
    assert 1 <= len(kept) < 4 and not (folder / 'episodes.csv').exists()

    again = run(*EVALUATION, '--jobs', '2', '--threads', '1', '--resume', '--output', str(folder))
    assert again.returncode == 0, again.stderr[-2000:]
    assert f'{len(kept)} done already' in again.stdout
    # the rows of the Ray workers (those kept) and of the local ones (the rest) are the local workers' rows
    assert sorted(rows_of(folder), key=str) == sorted(rows_of(local_evaluation), key=str)
    assert summary_of(folder) == summary_of(local_evaluation)


def test_episodes_that_fail_on_every_try_are_listed_with_their_error(tmp_path: Path) -> None:
    folder = tmp_path / 'data'
    result = run(*COLLECTION, '--policy', 'learned', '--param', f'policy:checkpoint:={tmp_path / "none.pt"}',
                 '--retries', '1', '--jobs', '2', '--output', str(folder))
    assert result.returncode == 1, result.stderr[-2000:]
    assert '2 of 2 episodes failed' in result.stderr and '--resume runs them again' in result.stderr
    for entry in index_of(folder):
        assert entry['tries'] == 2 and 'none.pt' in entry['error'] and entry['error'].startswith('CheckpointError')
    assert not list(folder.glob('episode_*'))  # no bag for an episode that never ran


def test_episodes_that_ask_ray_for_more_than_it_has_are_one_sentence_before_any_work(tmp_path: Path) -> None:
    result = run(*EVALUATION, '--engine', 'ray', '--jobs', '1', '--threads', '2', '--output', str(tmp_path / 'e'))
    assert result.returncode == 2, result.stderr[-2000:]
    assert result.stderr.strip().splitlines() == [
        'asr_evaluate: Each episode asks Ray for 2 CPUs and 0 GPUs, but the Ray cluster has 1 CPUs and 0 GPUs.']
    assert not (tmp_path / 'e').exists()
