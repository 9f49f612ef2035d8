"""Start and stop the project's nodes and commands as real processes in tests."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path
from typing import NamedTuple

from asr_common.bag.repair import count_written

ROOT = Path(__file__).resolve().parents[2]
SUPPORT = Path(__file__).resolve().parent
# Stand-in packages that fail to import, first on PYTHONPATH: a robot's install, without them.
NOT_ON_A_ROBOT = ('asr_sim_bridge', 'asr_experiments', 'open3d')


def robot_environment() -> dict[str, str]:
    """This environment with the simulator, the experiments package and open3d unimportable."""
    blocked = SUPPORT / 'robot_side' / 'blocked'
    return {**os.environ, 'PYTHONPATH': f"{blocked}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}


class Running(NamedTuple):
    """A started process and the file its output goes to."""

    process: subprocess.Popen
    log: Path

    def output(self) -> str:
        return self.log.read_text(errors='replace')


def start(argv: list[str], *, log: Path, cwd: Path | None = None, env: dict[str, str] | None = None) -> Running:
    """Start ``argv`` in its own process group (in ``env``, default this one), stdout and stderr into ``log``."""
    handle = log.open('wb')
    process = subprocess.Popen(
        argv, stdout=handle, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
        cwd=cwd, start_new_session=True, env={**(os.environ if env is None else env), 'PYTHONUNBUFFERED': '1'},
    )
    handle.close()
    return Running(process, log)


def wait_for_text(running: Running, text: str, *, timeout: float = 30.0, times: int = 1) -> None:
    """Wait until ``text`` appears in the process output (``times`` times); fail if it exits or times out."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if running.output().count(text) >= times:
            return
        if running.process.poll() is not None:
            raise AssertionError(f'process exited ({running.process.returncode}) before printing {text!r}:\n'
                                 f'{running.output()}')
        time.sleep(0.05)
    raise AssertionError(f'{text!r} did not appear within {timeout} s:\n{running.output()}')


def wait_for_written(running: Running, bag: Path, wanted: dict[str, int], *, timeout: float = 60.0) -> None:
    """Wait until the bag a running recorder writes holds ``wanted`` messages per topic on disk."""
    deadline = time.monotonic() + timeout
    written: dict[str, int] = {}
    while time.monotonic() < deadline:
        if list(bag.glob('*.mcap')):
            written = count_written(bag)
            if all(written.get(topic, 0) >= count for topic, count in wanted.items()):
                return
        if running.process.poll() is not None:
            raise AssertionError(f'process exited ({running.process.returncode}) with {written} written')
        time.sleep(0.05)
    raise AssertionError(f'{bag} held {written}, not {wanted}, after {timeout} s:\n{running.output()}')


def stop(running: Running, sig: int = signal.SIGINT, *, timeout: float = 20.0) -> int:
    """Send ``sig`` and wait for the exit code; kill the group if it does not exit."""
    if running.process.poll() is None:
        os.kill(running.process.pid, sig)
    try:
        return running.process.wait(timeout=timeout)
    finally:
        try:
            os.killpg(running.process.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


def recorder_argv(*, output: Path, topics: list[str], extra: list[str] = ()) -> list[str]:
    """Command line of the recorder node with a topic list given on the command line."""
    topic_list = '[' + ','.join(f'"{t}"' for t in topics) + ']'
    return ['episode_recorder', '--ros-args', '-p', f'output:={output}', '-p', f'topics:={topic_list}', *extra]
