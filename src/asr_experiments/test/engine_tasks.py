"""Tasks for the engine tests, importable by name in spawned workers and Ray workers alike."""

from __future__ import annotations

import multiprocessing
import os
import threading
from pathlib import Path

HELD: list = []  # what a worker keeps until it exits


def task(item: tuple[str, object]) -> object:
    """Do what ``item`` names: square a number, die once, always raise, hold a lock, hang, or report the worker's
    threads and IP."""
    kind, value = item
    if kind == 'square':
        return value * value
    if kind == 'die_once':  # the first try kills its worker process outright, as a segfault or the OOM killer would
        marker = Path(value)
        if not marker.exists():
            marker.touch()
            os._exit(3)
        return 'survived'
    if kind == 'die':
        os._exit(3)
    if kind == 'raise':
        raise ValueError(f'bad item {value}')
    if kind == 'hold_lock':  # a process-wide lock, as libraries keep (tqdm's write lock): a semaphore of the worker
        HELD.append(multiprocessing.get_context('spawn').Lock())
        return value
    if kind == 'hang':  # says which worker runs it (its pid, a line into the FIFO ``value``), then works for ever
        with open(value, 'w') as fifo:
            fifo.write(f'{os.getpid()}\n')
        threading.Event().wait()
    import torch  # noqa: F401, PLC0415 - so that its pool is among the counts

    from asr_common.threads import current_threads  # noqa: PLC0415

    address = None
    if value == 'ray':
        import ray  # noqa: PLC0415

        address = ray.util.get_node_ip_address()
    return current_threads()['torch'], address
