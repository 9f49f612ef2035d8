"""One DDS participant at a time is destroyed on this machine, per ROS domain.

Fast DDS 2.14 (Jazzy's) can hang for good while it destroys a participant: the destroying
thread waits, holding the participant's mutex in a tight loop, for a discovery callback in
progress to end, and that callback needs the same mutex to end. A callback runs when a remote
endpoint comes or goes, and the nodes of a launch that stop together remove theirs at the
moment each destroys its own participant. Taking turns removes that overlap: while one node
process destroys its node (endpoints first, then the participant), the others in the domain wait.
"""

from __future__ import annotations

import fcntl
import os
import tempfile
import threading
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from collections.abc import Iterator

# Destroying a node takes well under a second; a turn held longer belongs to a process that hangs
# (or a debugger), and the node then goes on without its turn rather than hang beside it.
TURN_WAIT_S = 5.0


def lock_path(*, domain_id: str | None = None) -> Path:
    """The lock file of this user's processes in ``domain_id`` (default: ROS_DOMAIN_ID, else 0)."""
    domain = os.environ.get('ROS_DOMAIN_ID', '0') if domain_id is None else domain_id
    return Path(tempfile.gettempdir()) / f'asr-dds-teardown-uid{os.getuid()}-domain{domain or "0"}.lock'


class _Waiter:
    """Takes the lock in a thread, so that the wait has a deadline; gives it back if the deadline passed first."""

    def __init__(self, path: Path) -> None:
        self._fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o600)
        self._decided = threading.Lock()
        self._taken = threading.Event()
        self._abandoned = False
        threading.Thread(target=self._take, name='teardown-turn', daemon=True).start()

    def _take(self) -> None:
        fcntl.flock(self._fd, fcntl.LOCK_EX)  # releases the GIL while it blocks
        with self._decided:
            if self._abandoned:
                self.release()
            else:
                self._taken.set()

    def wait(self, timeout_s: float) -> bool:
        """Whether the lock was taken within ``timeout_s``; if not, it is released as soon as it comes."""
        if self._taken.wait(timeout_s):
            return True
        with self._decided:
            self._abandoned = not self._taken.is_set()
            return not self._abandoned

    def release(self) -> None:
        fcntl.flock(self._fd, fcntl.LOCK_UN)
        os.close(self._fd)


@contextmanager
def turn(*, wait_s: float = TURN_WAIT_S, path: Path | None = None) -> Iterator[bool]:
    """Hold this machine's teardown turn for the domain; yields whether it was had within ``wait_s``."""
    waiter = _Waiter(lock_path() if path is None else path)
    had = waiter.wait(wait_s)
    try:
        yield had
    finally:
        if had:
            waiter.release()
