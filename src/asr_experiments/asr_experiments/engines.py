"""Episodes as tasks: in local worker processes or on a Ray cluster, each retried, any order.

Both engines take a module-level ``function`` and its ``items`` and yield one ``Outcome``
per item as it ends: its result, or the error it still raised (or the worker death it
still caused) after ``retries`` more tries. An item that fails never stops the others.

- LOCAL: ``processes`` spawned workers of ``threads`` threads each (one: in this
  process). A worker that dies breaks the pool; a new one takes over, and a try counts
  against the items the dead pool had started and not finished.
- RAY: one task per item, declaring ``threads`` CPUs (and ``gpus``); Ray retries a task
  whose worker died or which raised. ``address`` None starts a local instance of
  ``processes`` CPUs on the loopback interface only; ``auto`` or ``HOST:PORT`` joins a
  running cluster, whose nodes must run the same workspace (docs/scale-out.md says how).
"""

from __future__ import annotations

import multiprocessing
import os
import re
import signal
import sys
import traceback
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from enum import StrEnum
from typing import NamedTuple

from asr_common.errors import ConfigError
from asr_common.supervisor import die_with_parent
from asr_common.threads import limit_threads

# Without this, a local Ray instance on Linux binds its servers to the address other hosts reach it by.
RAY_LOOPBACK_ONLY = ('RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER', '0')


class Engine(StrEnum):
    LOCAL = 'local'
    RAY = 'ray'


class Outcome(NamedTuple):
    """How one item ended: ``result``, or ``error`` (one line, '' on success) after ``tries`` tries.

    Ray does not say how often it retried a task that succeeded: ``tries`` is then 1.
    """

    item: object
    result: object
    error: str
    tries: int


def run_tasks(function: Callable, items: Iterable, *, engine: Engine, processes: int, threads: int,
              retries: int = 2, address: str | None = None, gpus: float = 0.0) -> Iterator[Outcome]:
    """One ``Outcome`` per item of ``items`` as each ends (any order); see the module's docstring."""
    items = list(items)
    if engine is Engine.RAY:  # started at once: a bad address or too few CPUs is one sentence before any work
        ray = _start_ray(address=address, cpus=processes, threads=threads, gpus=gpus)
        return _on_ray(ray, function, items, threads=threads, retries=retries, gpus=gpus)
    return _in_processes(function, items, processes=processes, threads=threads, retries=retries)


def _error_line(exc: BaseException, *, text: str = '') -> str:
    """An exception as one line: its type, first message line and the last place it was raised at.

    A worker's exception comes with its traceback as text (``concurrent.futures``' remote
    traceback, Ray's task error); the last ``File`` line of that text names the place.
    """
    message = str(exc).strip().splitlines()
    text = text or str(getattr(exc.__cause__, 'tb', '')) or ''.join(traceback.format_tb(exc.__traceback__))
    places = re.findall(r'File "([^"]+)", line (\d+)', text)
    where = f' (at {os.path.basename(places[-1][0])}:{places[-1][1]})' if places else ''
    return f"{type(exc).__name__}: {message[0] if message else ''}{where}"


# --- local worker processes ---------------------------------------------------------------------------------------

_started = None  # in a worker: the queue it reports each item it starts on


def _start_worker(threads: int, started) -> None:
    """A worker's first act: ignore Ctrl-C (the driver stops the pool) and end with the driver (killed, it cannot),
    load numpy and torch, size their pools."""
    global _started
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    die_with_parent()
    import numpy  # noqa: F401, PLC0415
    import torch  # noqa: F401, PLC0415

    limit_threads(threads)
    _started = started


def _run_item(function: Callable, index: int, item: object) -> object:
    _started.put((index, os.getpid()))
    return function(item)


def _in_this_process(function: Callable, items: list, *, threads: int, retries: int) -> Iterator[Outcome]:
    limit_threads(threads)
    for item in items:
        for tries in range(1, retries + 2):
            try:
                result = function(item)
            except Exception as exc:  # noqa: BLE001 - an episode's error is reported, not raised
                error = _error_line(exc)
            else:
                yield Outcome(item, result, '', tries)
                break
        else:
            yield Outcome(item, None, error, retries + 1)


def _in_processes(function: Callable, items: list, *, processes: int, threads: int,
                  retries: int) -> Iterator[Outcome]:
    if processes <= 1:
        yield from _in_this_process(function, items, threads=threads, retries=retries)
        return
    tries = [0] * len(items)
    left = set(range(len(items)))
    context = multiprocessing.get_context('spawn')
    while left:
        started = context.SimpleQueue()
        pool = ProcessPoolExecutor(min(processes, len(left)), mp_context=context, initializer=_start_worker,
                                   initargs=(threads, started))
        finished: set[int] = set()
        try:
            running = {pool.submit(_run_item, function, i, items[i]): i for i in sorted(left)}
            workers = dict(pool._processes)  # noqa: SLF001 - their exit codes tell which one died
            broken = False
            while running and not broken:
                done, _ = wait(running, return_when=FIRST_COMPLETED)
                workers.update(pool._processes or {})  # noqa: SLF001
                for future in done:
                    index = running.pop(future)
                    try:
                        result = future.result()
                    except BrokenProcessPool:
                        broken = True
                        continue
                    except Exception as exc:  # noqa: BLE001 - an episode's error is reported, not raised
                        tries[index] += 1
                        if tries[index] <= retries:
                            running[pool.submit(_run_item, function, index, items[index])] = index
                            continue
                        yield Outcome(items[index], None, _error_line(exc), tries[index])
                    else:
                        tries[index] += 1
                        yield Outcome(items[index], result, '', tries[index])
                    finished.add(index)
                    left.discard(index)
        except BaseException:
            _stop(pool)
            raise
        if broken:
            _stop(pool)
        else:  # idle workers exit by themselves, so that what they hold (semaphores among it) is released
            pool.shutdown(wait=True)
        suspects = _culprits(_drain(started), workers) - finished
        for index in sorted(suspects & left):
            tries[index] += 1
            if tries[index] > retries:
                left.discard(index)
                yield Outcome(items[index], None, 'the worker process running it died', tries[index])


def _drain(queue) -> dict[int, int]:
    """The worker (pid) each item last started on."""
    out = {}
    while not queue.empty():
        index, pid = queue.get()
        out[index] = pid
    return out


def _culprits(started: dict[int, int], workers: dict) -> set[int]:
    """The items whose workers died of themselves (not of the pool's SIGTERM): all started ones if none did."""
    dead = {pid for pid, process in workers.items() if process.exitcode not in (None, 0, -signal.SIGTERM)}
    return {index for index, pid in started.items() if pid in dead} or set(started)


def _stop(pool: ProcessPoolExecutor) -> None:
    """Shut ``pool`` down now: queued items are cancelled and running workers terminated (after Ctrl-C too)."""
    processes = list((pool._processes or {}).values())  # noqa: SLF001 - Python 3.11 has no terminate_workers()
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        if process.is_alive():
            process.terminate()
    for process in processes:
        process.join()


# --- Ray -------------------------------------------------------------------------------------------------------------

def _in_ray_worker(function: Callable, threads: int, item: object) -> object:
    limit_threads(threads)
    return function(item)


def _check_feasible(resources: dict, *, threads: int, gpus: float) -> None:
    """ConfigError when no task could ever be placed: Ray would keep it pending without end."""
    if threads > resources.get('CPU', 0) or gpus > resources.get('GPU', 0):
        raise ConfigError(f"Each episode asks Ray for {threads} CPUs and {gpus:g} GPUs, but the Ray cluster has "
                          f"{resources.get('CPU', 0):g} CPUs and {resources.get('GPU', 0):g} GPUs.")


def _start_ray(*, address: str | None, cpus: int, threads: int, gpus: float):
    """Start a local Ray instance or join ``address``, or say in one sentence why not; the ``ray`` module."""
    if address is None:
        os.environ.setdefault(*RAY_LOOPBACK_ONLY)
    import ray  # noqa: PLC0415 - only the Ray engine needs it

    try:
        if address is None:  # this machine: its workers import what this process can (sys.path, not only PYTHONPATH)
            paths = {'env_vars': {'PYTHONPATH': os.pathsep.join(p for p in sys.path if p)}}
            ray.init(address='local', num_cpus=cpus, num_gpus=0 if gpus == 0 else None, include_dashboard=False,
                     log_to_driver=False, configure_logging=False, runtime_env=paths)  # 'local': never a running one
        else:
            ray.init(address=address, log_to_driver=False, configure_logging=False)
    except ConnectionError as exc:  # no cluster at that address
        raise ConfigError(f"Cannot join a Ray cluster at '{address}' ({str(exc).strip().splitlines()[0]}); start "
                          "one with 'ray start --head', or leave out --ray-address for a local instance.") from None
    try:
        _check_feasible(ray.cluster_resources(), threads=threads, gpus=gpus)
    except ConfigError:
        ray.shutdown()
        raise
    return ray


def _on_ray(ray, function: Callable, items: list, *, threads: int, retries: int, gpus: float) -> Iterator[Outcome]:
    try:
        task = ray.remote(_in_ray_worker).options(num_cpus=threads, num_gpus=gpus, max_retries=retries,
                                                  retry_exceptions=True)
        running = {task.remote(function, threads, item): item for item in items}
        while running:
            [ref], _ = ray.wait(list(running), num_returns=1)
            item = running.pop(ref)
            try:
                yield Outcome(item, ray.get(ref), '', 1)
            except ray.exceptions.RayTaskError as exc:
                yield Outcome(item, None, _error_line(exc.cause or exc, text=str(exc)), retries + 1)
            except ray.exceptions.RayError as exc:  # the worker died (WorkerCrashedError) or the node left
                yield Outcome(item, None, f'{type(exc).__name__}: {str(exc).strip().splitlines()[0]}', retries + 1)
    finally:  # no ray.cancel of what still runs: a forced cancel racing a task's reply can crash the driver, and
        ray.shutdown()  # the driver's leaving ends its job, whose tasks Ray then stops on every node
