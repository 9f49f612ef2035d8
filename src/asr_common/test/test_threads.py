"""Thread counts: a process limits torch, OpenMP and BLAS at once; the values of a threads parameter."""

from __future__ import annotations

import os

import numpy as np
import pytest
import torch

from asr_common.threads import available_cores, current_threads, limit_threads, resolve, share


def test_limiting_sets_every_loaded_pool_and_the_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    before = current_threads()
    monkeypatch.setenv('OMP_NUM_THREADS', 'unset')
    try:
        np.linalg.svd(np.ones((4, 4)))  # numpy's BLAS is loaded
        limit_threads(1)
        counts = current_threads()
        assert counts['torch'] == torch.get_num_threads() == 1
        assert len(counts) > 1 and set(counts.values()) == {1}
        assert os.environ['OMP_NUM_THREADS'] == '1'
    finally:
        limit_threads(max(before.values()))


def test_a_threads_parameter_and_the_share_of_several_processes() -> None:
    cores = available_cores()
    assert resolve(3) == 3 and resolve(0) == cores and resolve(0, spare=cores + 5) == 1
    assert share(processes=2, cores=2) == 1 and share(processes=1, cores=8) == 8 and share(processes=3, cores=2) == 1
    with pytest.raises(ValueError, match='at least 1'):
        limit_threads(0)
