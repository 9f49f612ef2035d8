"""Thread counts of processes that share the cores: torch, OpenMP and BLAS pools set on purpose.

Each library sizes its pool to every core by default, so two episodes side by side run
several times slower each than one alone. A process calls ``limit_threads`` once,
before its first heavy computation: it sets torch's intra-op pool, the OpenMP and BLAS
pools already loaded (threadpoolctl) and the environment variables that libraries
loaded later, and child processes, read.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

ENVIRONMENT = ('OMP_NUM_THREADS', 'MKL_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'NUMEXPR_NUM_THREADS')


def available_cores() -> int:
    """Cores this process may run on (its affinity mask, not the machine's count)."""
    return max(1, len(os.sched_getaffinity(0)))


def share(*, processes: int, cores: int | None = None) -> int:
    """Threads for each of ``processes`` processes that run side by side on ``cores`` (default: available)."""
    return max(1, (cores or available_cores()) // max(1, processes))


def resolve(count: int, *, spare: int = 0) -> int:
    """A ``threads`` parameter's value: itself when positive, else every core but ``spare`` (at least one)."""
    return count if count > 0 else max(1, available_cores() - spare)


def limit_threads(count: int) -> int:
    """Run torch, OpenMP and BLAS in this process on ``count`` threads; returns ``count``."""
    if count < 1:
        raise ValueError(f'a thread count must be at least 1, not {count}')
    for name in ENVIRONMENT:
        os.environ[name] = str(count)
    from threadpoolctl import threadpool_limits  # noqa: PLC0415 - only where threads are set

    threadpool_limits(limits=count)
    torch = sys.modules.get('torch')
    if torch is not None:
        torch.set_num_threads(count)
        try:
            torch.set_num_interop_threads(count)
        except RuntimeError:  # only before torch's first parallel work; the intra-op count is what matters
            pass
    return count


def current_threads(_item: object = None) -> dict[str, int]:
    """This process's pool sizes: torch's (when imported) and each loaded OpenMP or BLAS library's, by file name.

    Takes and ignores one argument, so that a worker pool can map it to ask its workers.
    """
    from threadpoolctl import threadpool_info  # noqa: PLC0415

    counts = {Path(info['filepath']).name: info['num_threads'] for info in threadpool_info()}
    torch = sys.modules.get('torch')
    return counts | ({'torch': torch.get_num_threads()} if torch is not None else {})
