"""One node started as a process and a test-side driver node that talks to it over DDS (the fuzz tests)."""

from __future__ import annotations

from contextlib import contextmanager
from pathlib import Path
from typing import Callable, Iterator, TypeVar

import rclpy
from processes import Running, start, stop, wait_for_text
from ros_watch import Watcher

W = TypeVar('W', bound=Watcher)


@contextmanager
def node_and_driver(argv: list[str], *, log: Path, ready: str, driver: Callable[[], W],
                    connected: Callable[[W], bool]) -> Iterator[tuple[Running, W]]:
    """Start ``argv``, wait for its ``ready`` log line and until ``connected(driver)``; stop both afterwards."""
    node = start(argv, log=log)
    rclpy.init()
    watcher = driver()
    try:
        wait_for_text(node, ready, timeout=120)
        watcher.spin_until(lambda: connected(watcher))
        yield node, watcher
    finally:
        watcher.node.destroy_node()
        rclpy.try_shutdown()
        stop(node)
