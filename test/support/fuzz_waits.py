"""The waits of the fuzz tests, which count what went wrong: a node that died (a crash) or an answer that did not
come (a hang); each failure names what it waited for."""

from __future__ import annotations

import time
from typing import Callable

import rclpy
from processes import Running


class FuzzCounts(dict):
    """What a fuzz counts on one node, by kind (tried, dropped, ..., crashes, hangs)."""

    def __init__(self, kinds: tuple[str, ...]) -> None:
        super().__init__(dict.fromkeys(kinds, 0))
        self.failures: set[str] = set()  # hypothesis replays a failing example: count its crash or hang once


def _count(counts: FuzzCounts, kind: str, what: str) -> None:
    key = kind if kind == 'crashes' else f'{kind}: {what}'
    if key not in counts.failures:
        counts.failures.add(key)
        counts[kind] += 1


def fuzz_counts(*kinds: str) -> FuzzCounts:
    """The counts of a fuzz on one node: ``kinds`` (tried, dropped, ...), then crashes and hangs."""
    return FuzzCounts((*kinds, 'crashes', 'hangs'))


def print_counts(name: str, counts: dict[str, int]) -> None:
    print(f'\n{name} fuzz: ' + ', '.join(f'{kind} {count}' for kind, count in counts.items()))


def wait_for(watcher, running: Running, counts: FuzzCounts, predicate: Callable[[], bool], what: str, *,
             timeout: float = 60.0) -> None:
    """Spin ``watcher`` until ``predicate()``; a crash when ``running`` exits first, a hang after ``timeout``."""
    deadline = time.monotonic() + timeout
    while not predicate():
        if running.process.poll() is not None:
            _count(counts, 'crashes', what)
            raise AssertionError(f'the node exited ({running.process.returncode}) while the test waited for {what}:\n'
                                 f'{running.output()[-3000:]}')
        if time.monotonic() > deadline:
            _count(counts, 'hangs', what)
            raise AssertionError(f'{what} did not arrive within {timeout:g} s:\n{running.output()[-3000:]}')
        rclpy.spin_once(watcher.node, timeout_sec=0.02)


def lines(running: Running, text: str, count: int) -> Callable[[], bool]:
    """Whether the output holds ``text`` ``count`` times (a predicate for ``wait_for``)."""
    return lambda: running.output().count(text) >= count
