"""Worker processes run with the thread count they are given, whatever the machine has."""

from __future__ import annotations

from asr_common.threads import current_threads
from asr_experiments.workers import in_workers


def test_each_worker_limits_torch_openmp_and_blas_to_its_share() -> None:
    reports = list(in_workers(current_threads, range(2), processes=2, threads=1))
    assert len(reports) == 2
    for counts in reports:
        assert counts['torch'] == 1 and set(counts.values()) == {1}, counts

