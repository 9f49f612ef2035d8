"""Both engines run real worker processes (spawned ones, and a local Ray instance of 2 CPUs on loopback): the
same results, retries after a raise and after a worker's death, failures reported while the others finish."""

from __future__ import annotations

import os
import select
import signal
import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from engine_tasks import task  # noqa: E402

from asr_experiments.engines import Engine, run_tasks  # noqa: E402


def mixed_items(folder: Path, engine: Engine) -> list[tuple[str, object]]:
    return [('square', 3), ('die_once', str(folder / f'{engine}.died')), ('raise', 5), ('square', 4),
            ('info', str(engine))]


def outcomes_by_item(engine: Engine, items: list, *, processes: int = 2, retries: int = 2) -> dict:
    return {o.item: o for o in run_tasks(task, items, engine=engine, processes=processes, threads=1,
                                         retries=retries)}


@pytest.mark.parametrize('engine', [pytest.param(e, marks=pytest.mark.slow) if e is Engine.RAY else e for e in Engine])
def test_an_engine_retries_a_raise_and_a_dead_worker_and_finishes_the_rest(engine: Engine, tmp_path: Path) -> None:
    items = mixed_items(tmp_path, engine)
    outcomes = outcomes_by_item(engine, items, retries=2)
    assert set(outcomes) == set(items)  # one outcome per item, whatever failed
    assert outcomes[('square', 3)].result == 9 and outcomes[('square', 4)].result == 16
    died = outcomes[items[1]]
    assert (died.result, died.error) == ('survived', '')  # its second try ran in a new worker
    if engine is Engine.LOCAL:
        assert died.tries == 2
    failed = outcomes[('raise', 5)]
    assert failed.result is None and failed.tries == 3
    assert failed.error.startswith('ValueError: bad item 5') and 'engine_tasks.py' in failed.error
    threads, address = outcomes[items[4]].result
    assert threads == 1  # each worker on the threads it was given, not on every core
    assert address == ('127.0.0.1' if engine is Engine.RAY else None)  # a local Ray instance stays on loopback


@pytest.mark.slow
def test_a_worker_that_dies_on_every_try_is_reported_and_the_others_finish(tmp_path: Path) -> None:
    items = [('square', 2), ('die', None), ('square', 5), ('square', 6)]
    outcomes = outcomes_by_item(Engine.LOCAL, items, retries=1)
    assert [outcomes[i].result for i in (items[0], items[2], items[3])] == [4, 25, 36]
    assert outcomes[('die', None)].error == 'the worker process running it died'
    assert outcomes[('die', None)].tries == 2


def test_one_process_runs_the_items_here_and_retries_a_raise() -> None:
    outcomes = outcomes_by_item(Engine.LOCAL, [('square', 7), ('raise', 1)], processes=1, retries=1)
    assert outcomes[('square', 7)].result == 49 and outcomes[('square', 7)].tries == 1
    assert outcomes[('raise', 1)].tries == 2 and 'bad item 1' in outcomes[('raise', 1)].error


def ended_within(pid: int, timeout: float) -> bool:
    """Whether process ``pid`` (not a child of ours) ends within ``timeout`` seconds: its pidfd turns readable."""
    try:
        handle = os.pidfd_open(pid)
    except ProcessLookupError:
        return True
    try:
        return bool(select.select([handle], [], [], timeout)[0])
    finally:
        os.close(handle)


def test_the_workers_end_with_their_driver_even_when_it_is_killed(tmp_path: Path) -> None:
    """A driver stopped by SIGKILL (or a scheduler's SIGTERM) runs no clean-up; its workers must not work on."""
    fifo = tmp_path / 'workers'
    os.mkfifo(fifo)
    reader = os.open(fifo, os.O_RDWR | os.O_NONBLOCK)  # read-write: it never blocks, and never reads an end
    program = (f'import sys; sys.path.insert(0, {str(Path(__file__).resolve().parent)!r}); from engine_tasks import '
               'task; from asr_experiments.engines import Engine, run_tasks; '
               f'list(run_tasks(task, [("hang", {str(fifo)!r})] * 2, engine=Engine.LOCAL, processes=2, threads=1, '
               'retries=0))')
    driver = subprocess.Popen([sys.executable, '-c', program])
    text = b''
    try:
        while text.count(b'\n') < 2 and select.select([reader], [], [], 120)[0]:
            text += os.read(reader, 100)
    finally:
        driver.kill()
        driver.wait()
        os.close(reader)
    workers = [int(line) for line in text.split()]
    assert len(workers) == 2, f'the workers never started (the driver ended with code {driver.returncode})'
    lasting = [pid for pid in workers if not ended_within(pid, 60)]
    for pid in lasting:  # so that a failure leaves nothing running beside the next tests
        os.kill(pid, signal.SIGKILL)
    assert not lasting, 'a worker outlived its driver'


def test_a_finished_run_lets_its_workers_exit_so_nothing_they_hold_is_left_behind() -> None:
    """Idle workers terminated at the end leave their semaphores to the resource tracker, which then warns."""
    program = ('import sys; sys.path.insert(0, sys.argv[1])\n'
               'from engine_tasks import task\n'
               'from asr_experiments.engines import Engine, run_tasks\n'
               "items = [('hold_lock', 1), ('hold_lock', 2), ('hold_lock', 3), ('hold_lock', 4)]\n"
               'outcomes = list(run_tasks(task, items, engine=Engine.LOCAL, processes=2, threads=1, retries=0))\n'
               'assert all(not o.error for o in outcomes), outcomes\n')
    result = subprocess.run([sys.executable, '-c', program, str(Path(__file__).resolve().parent)],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-2000:]
    assert 'leaked' not in result.stderr, result.stderr[-2000:]
