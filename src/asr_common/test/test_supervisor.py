"""The supervisor on plain processes: crashes are named, stops escalate, nothing is left behind.

Every stop is sent once the children say they are ready (a loaded machine may take seconds to
start Python), and no test asserts a wall time.
"""

from __future__ import annotations

import io
import os
import signal
import sys
import threading
import time

from asr_common.launch_description import NodeSpec
from asr_common.supervisor import Outcome, Supervisor, describe_exit

PY = sys.executable


def python_node(name: str, code: str, *, required: bool = False) -> NodeSpec:
    return NodeSpec(name, (PY, '-c', code), required)


class Output(io.StringIO):
    """The supervisor's output, with an event set once ``marker`` has been written."""

    def __init__(self, marker: str) -> None:
        super().__init__()
        self.marker, self.seen = marker, threading.Event()

    def write(self, text: str) -> int:
        written = super().write(text)
        if self.marker in self.getvalue():
            self.seen.set()
        return written


def stop_once(out: Output, supervisor: Supervisor) -> None:
    """Ask ``supervisor`` to stop (SIGINT) when ``out`` has seen its marker."""
    def stop() -> None:
        assert out.seen.wait(timeout=300), f'no child wrote {out.marker!r}'
        supervisor.request_stop(signal.SIGINT)
    threading.Thread(target=stop, daemon=True).start()


def alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # A zombie still answers kill(0); it holds no resources and is not running.
    with open(f'/proc/{pid}/stat') as stat:
        return stat.read().split(')')[-1].split()[0] != 'Z'


def test_crashing_child_is_named_and_others_are_stopped() -> None:
    out = io.StringIO()
    nodes = [
        python_node('steady', 'import time; time.sleep(60)'),
        python_node('crasher', 'import time; time.sleep(0.3); raise SystemExit(3)'),
    ]
    supervisor = Supervisor(nodes, stop_timeout=5.0, out=out)
    result = supervisor.run()
    assert result.outcome is Outcome.NODE_DIED
    assert result.returncode != 0
    assert result.failed == ('crasher',)
    assert "node 'crasher' died (exit code 3)" in out.getvalue()
    assert "node 'steady' stopped" in out.getvalue()


def test_required_child_ends_the_launch_cleanly() -> None:
    out = io.StringIO()
    nodes = [python_node('server', 'import time; time.sleep(60)'), python_node('job', 'print("done")', required=True)]
    result = Supervisor(nodes, out=out).run()
    assert (result.outcome, result.returncode) == (Outcome.REQUIRED_EXITED, 0)
    assert '[job] done' in out.getvalue()


def test_child_ignoring_sigint_is_escalated_and_reported() -> None:
    out = Output('[stubborn] ready')
    code = ('import signal, time; signal.signal(signal.SIGINT, signal.SIG_IGN); '
            'print("ready", flush=True); time.sleep(600)')
    supervisor = Supervisor([python_node('stubborn', code)], stop_timeout=0.5, out=out)
    stop_once(out, supervisor)
    result = supervisor.run()  # SIGTERM after 0.5 s, long before the child's 600 s are up
    assert result.outcome is Outcome.STOPPED
    assert result.returncode == 1 and result.failed == ('stubborn',)
    assert "node 'stubborn' did not stop cleanly (signal SIGTERM)" in out.getvalue()


def test_a_node_that_hangs_on_its_way_out_shows_where_before_it_is_killed() -> None:
    out = Output('[hanging] ready')
    code = ('import threading\n'
            'from asr_common import node_runtime\n'
            'stop = node_runtime.init(None)\n'
            'print("ready", flush=True)\n'
            'stop.wait()\n'
            'lock = threading.Lock(); lock.acquire()\n'
            'def wait_forever():\n'
            '    lock.acquire()\n'
            'wait_forever()\n')
    supervisor = Supervisor([python_node('hanging', code)], stop_timeout=1.0, out=out)
    stop_once(out, supervisor)
    result = supervisor.run()  # SIGINT, then SIGTERM (the stacks), then SIGKILL
    text = out.getvalue()
    assert result.failed == ('hanging',) and "did not stop cleanly (signal SIGKILL)" in text, text
    assert 'most recent call first' in text and 'in wait_forever' in text, text


def test_grandchildren_are_not_left_behind(tmp_path) -> None:
    pid_file = tmp_path / 'grandchild.pid'
    code = (
        'import subprocess, time; '
        f'p = subprocess.Popen(["sleep", "300"]); open("{pid_file}", "w").write(str(p.pid)); time.sleep(60)'
    )
    supervisor = Supervisor([python_node('parent', code)], stop_timeout=2.0, out=io.StringIO())

    def stop_when_started() -> None:
        while not pid_file.exists() or not pid_file.read_text():
            time.sleep(0.05)
        supervisor.request_stop(signal.SIGINT)

    threading.Thread(target=stop_when_started, daemon=True).start()
    supervisor.run()
    grandchild = int(pid_file.read_text())
    deadline = time.monotonic() + 60  # a wait for init to reap it, not a limit on how fast
    while alive(grandchild) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not alive(grandchild)


def test_describe_exit() -> None:
    assert describe_exit(2) == 'exit code 2'
    assert describe_exit(-signal.SIGSEGV) == 'signal SIGSEGV'


def test_a_stop_last_node_keeps_running_until_the_others_have_stopped(tmp_path) -> None:
    log = tmp_path / 'order.txt'
    # Each writes its name when its SIGINT comes; the producer takes 0.5 s to stop (as a flush would).
    template = ('import signal, sys, time\n'
                'def stop(*_):\n'
                '    open({log!r}, "a").write("{name} got SIGINT at %f\\n" % time.monotonic())\n'
                '    time.sleep({delay})\n'
                '    open({log!r}, "a").write("{name} stopped at %f\\n" % time.monotonic())\n'
                '    sys.exit(0)\n'
                'signal.signal(signal.SIGINT, stop)\n'
                'open({log!r}, "a").write("{name} ready at 0\\n")\n'
                'time.sleep(600)\n')
    # The tour ends (and the launch with it) once both have their handler in place.
    tour = (f'import os, time\nlog = {str(log)!r}\n'
            'while not os.path.exists(log) or open(log).read().count("ready") < 2:\n'
            '    time.sleep(0.01)\n')
    nodes = [
        NodeSpec('recorder', (PY, '-c', template.format(log=str(log), name='recorder', delay=0.0)), False, True),
        NodeSpec('producer', (PY, '-c', template.format(log=str(log), name='producer', delay=0.5)), False),
        python_node('tour', tour, required=True),
    ]
    result = Supervisor(nodes, stop_timeout=5.0, out=io.StringIO()).run()
    assert result.outcome is Outcome.REQUIRED_EXITED
    events = {' '.join(line.split()[:2]): float(line.split()[-1]) for line in log.read_text().splitlines()}
    assert events['recorder got'] > events['producer stopped']  # the recorder outlived what the producer sent
