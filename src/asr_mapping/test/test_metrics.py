"""The image metrics behave as their definitions say."""

from __future__ import annotations

import numpy as np
import pytest

from asr_mapping.metrics import depth_mae, psnr, ssim


def test_psnr_and_ssim() -> None:
    rng = np.random.default_rng(0)
    image = rng.random((32, 32, 3))
    assert psnr(image, image) == float('inf')
    assert ssim(image, image) == pytest.approx(1.0)
    noisy = np.clip(image + rng.normal(0, 0.1, image.shape), 0, 1)
    assert psnr(noisy, image) == pytest.approx(10 * np.log10(1 / np.mean((noisy - image) ** 2)))
    assert 0.0 < ssim(noisy, image) < 0.95
    assert ssim(np.zeros_like(image), image) < 0.1


def test_depth_mae_counts_missing_predictions() -> None:
    truth = np.array([[1.0, 2.0], [0.0, 3.0]])
    prediction = np.array([[1.5, np.nan], [5.0, 3.0]])
    assert depth_mae(prediction, truth) == pytest.approx((0.5 + 2.0 + 0.0) / 3)
