"""A test-side rclpy node that spins until a condition holds and calls services."""

from __future__ import annotations

import time

import rclpy


class Watcher:
    """Owns a node; subclasses add the subscriptions a test watches."""

    def __init__(self, name: str) -> None:
        self.node = rclpy.create_node(name)

    def spin_until(self, predicate, timeout: float = 120.0, *, what: str = '', running=None) -> None:
        """Spin until ``predicate()``; on a timeout the failure names ``what`` and shows the end of the output of
        ``running`` (a processes.Running), so that a rare failure can be read afterwards."""
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() >= deadline:
                tail = '' if running is None else f':\n{running.output()[-4000:]}'
                raise AssertionError(f"timed out{f' waiting for {what}' if what else ''}{tail}")
            rclpy.spin_once(self.node, timeout_sec=0.05)

    def call(self, client, request):
        assert client.wait_for_service(timeout_sec=30)
        future = client.call_async(request)
        self.spin_until(future.done)
        return future.result()
