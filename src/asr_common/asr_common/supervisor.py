"""Run a node set as separate OS processes, show their logs and stop them together.

Each child runs in its own session (so a terminal's Ctrl-C reaches only the
supervisor, which forwards it) and dies with the supervisor if that is killed.
Stopping escalates per child: SIGINT, then SIGTERM, then SIGKILL of its whole
process group, so that no process is left behind. Nodes marked ``stop_last`` (the
recorder) are stopped only once the others have exited, so that what those flush on
their way out is still received.
"""

from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import sys
import threading
import time
from enum import Enum
from typing import TYPE_CHECKING, NamedTuple, TextIO

if TYPE_CHECKING:
    from collections.abc import Sequence

    from asr_common.launch_description import NodeSpec

_PR_SET_PDEATHSIG = 1
_COLOURS = ('36', '33', '35', '32', '34', '31')


class Outcome(Enum):
    """Why a launch ended."""

    ALL_EXITED = 'every node exited'
    REQUIRED_EXITED = 'a required node finished'
    NODE_DIED = 'a node died'
    STOPPED = 'stopped by a signal'


class LaunchResult(NamedTuple):
    """How a launch ended and with which exit status."""

    outcome: Outcome
    returncode: int
    failed: tuple[str, ...]  # names of nodes that exited with an error


def describe_exit(returncode: int) -> str:
    """'exit code 3' or 'signal SIGSEGV' for a Popen return code."""
    if returncode < 0:
        try:
            return f'signal {signal.Signals(-returncode).name}'
        except ValueError:
            return f'signal {-returncode}'
    return f'exit code {returncode}'


def die_with_parent() -> None:
    """Have the kernel send this process SIGTERM when its parent dies, even of SIGKILL (Linux), so that no child
    of a killed driver or launcher goes on working, or writing, alone."""
    libc = ctypes.CDLL(None, use_errno=True)
    libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)


def _child_setup() -> None:
    os.setsid()
    die_with_parent()


class Supervisor:
    """Starts, watches and stops the processes of one launch."""

    def __init__(self, nodes: Sequence[NodeSpec], *, stop_timeout: float = 10.0, out: TextIO = sys.stdout) -> None:
        self._nodes = list(nodes)
        self._stop_timeout = stop_timeout
        self._out = out
        self._lock = threading.Lock()
        self._stop_signal: int | None = None
        self._wake = threading.Event()
        self._children: dict[str, subprocess.Popen] = {}
        self._stop_last = {spec.name: spec.stop_last for spec in nodes}
        self._readers: list[threading.Thread] = []
        self._reported: set[str] = set()
        self._colour = out.isatty() if hasattr(out, 'isatty') else False

    def say(self, text: str) -> None:
        """A line of the supervisor's own, between the children's."""
        with self._lock:
            print(f'[launch] {text}', file=self._out, flush=True)

    def request_stop(self, signum: int, _frame: object = None) -> None:
        """Signal handler: stop every child and end the launch."""
        self._stop_signal = signum
        self._wake.set()

    def run(self) -> LaunchResult:
        """Start every node, wait for the launch to end, stop what is left."""
        env = {**os.environ, 'PYTHONUNBUFFERED': '1'}
        for spec in self._nodes:
            self._children[spec.name] = subprocess.Popen(
                spec.argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                env=env, preexec_fn=_child_setup,
            )
            self.say(f"started '{spec.name}' (pid {self._children[spec.name].pid})")
        for index, spec in enumerate(self._nodes):
            thread = threading.Thread(target=self._relay, args=(spec.name, index), daemon=True)
            thread.start()
            self._readers.append(thread)
        try:
            result = self._watch()
        finally:
            unclean = self._stop_all()
        for thread in self._readers:
            thread.join(timeout=2.0)
        if unclean and result.returncode == 0:
            return LaunchResult(result.outcome, 1, tuple(unclean))
        return result

    def _watch(self) -> LaunchResult:
        required = {n.name for n in self._nodes if n.required}
        while True:
            if self._stop_signal is not None:
                self.say(f'{signal.Signals(self._stop_signal).name} received; stopping every node')
                return LaunchResult(Outcome.STOPPED, 0, ())
            for name, child in self._children.items():
                code = child.poll()
                if code is None or name in self._reported:
                    continue
                self._reported.add(name)
                if code != 0:
                    self.say(f"node '{name}' died ({describe_exit(code)}); stopping every node")
                    return LaunchResult(Outcome.NODE_DIED, 1, (name,))
                if name in required:
                    self.say(f"required node '{name}' finished; stopping every node")
                    return LaunchResult(Outcome.REQUIRED_EXITED, 0, ())
                self.say(f"node '{name}' finished")
            if all(child.poll() is not None for child in self._children.values()):
                return LaunchResult(Outcome.ALL_EXITED, 0, ())
            self._wake.wait(0.05)

    def _stop_all(self) -> list[str]:
        """Stop every child that still runs, the stop_last ones after the rest.

        Returns those that did not stop cleanly.
        """
        for last in (False, True):
            group = [self._children[n] for n in self._children if self._stop_last.get(n, False) is last]
            self._stop(group)
        unclean = []
        for name, child in self._children.items():
            code = child.wait()
            _signal_group(child.pid, signal.SIGKILL)  # grandchildren left in the group
            if name in self._reported:
                continue
            if code in (0, -signal.SIGINT):  # ending on the forwarded SIGINT is a clean stop
                self.say(f"node '{name}' stopped")
            else:
                self.say(f"node '{name}' did not stop cleanly ({describe_exit(code)})")
                unclean.append(name)
        return unclean

    def _stop(self, children: list[subprocess.Popen]) -> None:
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            alive = [c for c in children if c.poll() is None]
            if not alive:
                break
            for child in alive:
                _signal_group(child.pid, sig)
            deadline = time.monotonic() + self._stop_timeout
            while time.monotonic() < deadline and any(c.poll() is None for c in alive):
                time.sleep(0.02)

    def _relay(self, name: str, index: int) -> None:
        child = self._children[name]
        assert child.stdout is not None
        prefix = f'\033[{_COLOURS[index % len(_COLOURS)]}m[{name}]\033[0m' if self._colour else f'[{name}]'
        for raw in iter(child.stdout.readline, b''):
            line = raw.decode('utf-8', errors='replace').rstrip('\n')
            with self._lock:
                print(f'{prefix} {line}', file=self._out, flush=True)
        child.stdout.close()


def _signal_group(pid: int, sig: int) -> None:
    try:
        os.killpg(pid, sig)
    except (ProcessLookupError, PermissionError):
        pass
