"""Episodes in worker processes, each with its share of the cores.

Every library sizes its thread pools to all cores, so workers side by side would each
run several times slower than one alone; each worker limits its threads before its
first episode (asr_common.threads).
"""

from __future__ import annotations

import argparse
import multiprocessing
from collections.abc import Callable, Iterable, Iterator
from typing import TypeVar

from asr_common.errors import ConfigError
from asr_common.threads import available_cores, limit_threads, share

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


def add_worker_arguments(parser: argparse.ArgumentParser, *, over_dds_help: str) -> None:
    """``--jobs``, ``--threads`` and ``--over-dds``, which ``jobs_of`` reads back."""
    parser.add_argument('--jobs', type=int, default=None,
                        help='worker processes, one episode each at a time (default: one per core; '
                             'with --over-dds the episodes run one after another)')
    parser.add_argument('--over-dds', action='store_true', help=over_dds_help)
    parser.add_argument('--threads', type=int, default=0,
                        help='torch, OpenMP and BLAS threads per worker '
                             '(default 0: the cores shared out among the workers)')


def jobs_of(args: argparse.Namespace) -> int:
    """The worker processes asked for (one per core by default, one over DDS); ConfigError for bad counts."""
    jobs = args.jobs if args.jobs is not None else (1 if args.over_dds else available_cores())
    if jobs < 1 or args.threads < 0:
        raise ConfigError('--jobs must be at least 1 and --threads 0 or more.')
    if args.over_dds and (jobs > 1 or args.threads):
        raise ConfigError('--over-dds runs the episodes one after another in one node graph, whose nodes take their '
                          'threads from their YAML files; leave out --jobs and --threads.')
    return jobs
