"""The worker options of the episode commands, and episodes in worker processes with their share of the cores.

Every library sizes its thread pools to all cores, so workers side by side would each
run several times slower than one alone; each worker limits its threads before its
first episode (asr_common.threads). The engines themselves are in ``asr_experiments.engines``.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Iterable, Iterator
from typing import TypeVar

from asr_common.errors import ConfigError
from asr_common.threads import available_cores, share
from asr_experiments.engines import Engine, run_tasks

Item = TypeVar('Item')
Result = TypeVar('Result')


def default_threads(processes: int) -> int:
    """Threads for each of ``processes`` workers on this process's cores."""
    return share(processes=processes)


def in_workers(function: Callable[[Item], Result], items: Iterable[Item], *, processes: int,
               threads: int) -> Iterator[Result]:
    """``function`` over ``items`` as they finish (any order), no retries; in this process when ``processes`` is 1.

    ``function`` must be importable by name (a module-level function): workers are spawned.
    An item that raises stops the iteration with a RuntimeError that names its error.
    """
    for outcome in run_tasks(function, items, engine=Engine.LOCAL, processes=processes, threads=threads, retries=0):
        if outcome.error:
            raise RuntimeError(f'a worker failed: {outcome.error}')
        yield outcome.result


def add_worker_arguments(parser: argparse.ArgumentParser, *, over_dds_help: str) -> None:
    """``--jobs``, ``--threads``, ``--engine``, ``--ray-address``, ``--retries``, ``--resume`` and ``--over-dds``."""
    parser.add_argument('--jobs', type=int, default=None,
                        help='worker processes, one episode each at a time (default: one per core; with --engine '
                             'ray the CPUs of the local Ray instance; with --over-dds the episodes run one after '
                             'another)')
    parser.add_argument('--threads', type=int, default=0,
                        help='torch, OpenMP and BLAS threads per worker, the CPUs each Ray task declares '
                             '(default 0: the cores shared out among the workers; with --engine ray, 1)')
    parser.add_argument('--engine', type=Engine, choices=list(Engine), default=Engine.LOCAL, metavar='{local,ray}',
                        help="where the episodes run: 'local' worker processes (default) or one Ray task each")
    parser.add_argument('--ray-address', default=None, metavar='ADDRESS',
                        help="with --engine ray: 'auto' or HOST:PORT joins a running cluster (default: a local "
                             'Ray instance on this machine, loopback only, started and stopped by the command)')
    parser.add_argument('--retries', type=int, default=2,
                        help='tries after the first for an episode that raised or whose worker died (default 2)')
    parser.add_argument('--resume', action='store_true',
                        help="go on with an interrupted run in the same --output: only the episodes its "
                             'progress.jsonl does not list as done are run')
    parser.add_argument('--over-dds', action='store_true', help=over_dds_help)


def jobs_of(args: argparse.Namespace) -> int:
    """The worker processes (or local Ray CPUs) asked for; ConfigError for counts and options that do not fit."""
    jobs = args.jobs if args.jobs is not None else (1 if args.over_dds else available_cores())
    if jobs < 1 or args.threads < 0 or args.retries < 0:
        raise ConfigError('--jobs must be at least 1, --threads 0 or more and --retries 0 or more.')
    if args.over_dds and (jobs > 1 or args.threads):
        raise ConfigError('--over-dds runs the episodes one after another in one node graph, whose nodes take their '
                          "threads from their own parameters; leave out --jobs and --threads.")
    if args.over_dds and (args.engine is Engine.RAY or args.resume):
        raise ConfigError('--over-dds runs its episodes in one node graph; it takes neither --engine ray nor --resume.')
    if args.ray_address is not None and args.engine is not Engine.RAY:
        raise ConfigError('--ray-address is for --engine ray.')
    if args.ray_address is not None and args.jobs is not None:
        raise ConfigError("--jobs sizes a local Ray instance; a running cluster's CPUs decide how many episodes "
                          'run at once, so leave out --jobs with --ray-address.')
    return jobs


def threads_of(args: argparse.Namespace, jobs: int) -> int:
    """Threads per worker: as asked, else the cores shared out (local) or 1 (a Ray task's CPU)."""
    if args.threads:
        return args.threads
    return 1 if args.engine is Engine.RAY else default_threads(jobs)


def gpus_of(overrides: list[str]) -> float:
    """GPUs a Ray task declares: one when the settings put the mapper or the policy on CUDA, else none."""
    devices = [o.split(':=', 1)[1] for o in overrides if o.startswith(('mapping:device:=', 'policy:device:='))]
    return 1.0 if any(d.startswith('cuda') for d in devices) else 0.0


def engine_place(args: argparse.Namespace, jobs: int) -> str:
    """Where the episodes run, for the commands' first line: 'on 2 processes', 'on a local Ray instance of 2 CPUs'."""
    if args.engine is not Engine.RAY:
        return f'on {jobs} processes'
    return f'on Ray at {args.ray_address}' if args.ray_address else f'on a local Ray instance of {jobs} CPUs'
