"""Episodes in worker processes, each with its share of the cores.

Every library sizes its thread pools to all cores, so workers side by side would each
run several times slower than one alone; each worker limits its threads before its
first episode (asr_common.threads).
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Callable, Iterable, Iterator
from typing import TypeVar

from asr_common.threads import limit_threads, share

Item = TypeVar('Item')
Result = TypeVar('Result')


def _start_worker(threads: int) -> None:
    """A worker's first act: load the episodes' numeric libraries, then size their pools."""
    import numpy  # noqa: F401, PLC0415
    import torch  # noqa: F401, PLC0415

    limit_threads(threads)


def default_threads(processes: int) -> int:
    """Threads for each of ``processes`` workers on this process's cores."""
    return share(processes=processes)


def in_workers(function: Callable[[Item], Result], items: Iterable[Item], *, processes: int,
               threads: int) -> Iterator[Result]:
    """``function`` over ``items`` as they finish (any order); in this process when ``processes`` is 1.

    ``function`` must be importable by name (a module-level function): workers are spawned.
    """
    if processes <= 1:
        limit_threads(threads)
        yield from map(function, items)
        return
    context = multiprocessing.get_context('spawn')
    with context.Pool(processes, initializer=_start_worker, initargs=(threads,)) as pool:
        yield from pool.imap_unordered(function, items)
