"""One node started as a process and a test-side driver node that talks to it over DDS (the fuzz tests)."""

from __future__ import annotations

from contextlib import AbstractContextManager, ExitStack, contextmanager
from pathlib import Path
from typing import Callable, Generic, Iterator, TypeVar

import rclpy
from processes import Running, start, stop, wait_for_text
from ros_watch import Watcher

W = TypeVar('W', bound=Watcher)
S = TypeVar('S')


@contextmanager
def node_and_driver(argv: list[str], *, log: Path, ready: str, driver: Callable[[], W],
                    connected: Callable[[W], bool]) -> Iterator[tuple[Running, W]]:
    """Start ``argv``, wait for its ``ready`` log line and until ``connected(driver)``; stop both afterwards.

    The node is stopped whatever fails on the way (the driver's start included), so that no node outlives its test.
    """
    with ExitStack() as cleanup:
        node = start(argv, log=log)
        cleanup.callback(stop, node)
        rclpy.init()
        cleanup.callback(rclpy.try_shutdown)
        watcher = driver()
        cleanup.callback(watcher.node.destroy_node)
        wait_for_text(node, ready, timeout=120)
        watcher.spin_until(lambda: connected(watcher))
        yield node, watcher


class Turns:
    """Lets one node of a module's fixtures run at a time: two would hear each other's topics (one ROS domain, the
    same names), and node_and_driver's driver takes rclpy's one default context."""

    def __init__(self) -> None:
        self.stack, self.holder = ExitStack(), None

    def __enter__(self) -> Turns:
        return self

    def __exit__(self, *_) -> None:
        self.end()

    def end(self) -> None:
        """Stop the node that runs, and its driver."""
        self.stack.close()
        self.stack, self.holder = ExitStack(), None


class NodeFixture(Generic[S]):
    """A module fixture's node, started when a test first needs it, and afresh when a test has ended it (exit code 0:
    a player played to its end, a recorder stopped) or when another fixture's node has had its turn since. A node
    that crashed stays as it is, for the tests after to fail on.

    ``open_node()`` opens the node and its state, whose ``node`` is the processes.Running; the state of a fresh node
    counts from nothing again, so a test that needs a fuzz to have run on its node runs it when it has not.
    """

    def __init__(self, open_node: Callable[[], AbstractContextManager[S]], turns: Turns) -> None:
        self._open_node, self._turns, self._state = open_node, turns, None

    def running(self) -> S:
        """The state of this fixture's node, started now where the class says."""
        if self._turns.holder is not self or self._state.node.process.poll() == 0:
            self._turns.end()
            self._state = self._turns.stack.enter_context(self._open_node())
            self._turns.holder = self
        return self._state
