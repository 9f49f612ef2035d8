"""The image metrics behave as their definitions say."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from torchmetrics.functional.image import structural_similarity_index_measure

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


@pytest.mark.parametrize('shape', [(64, 64), (160, 200), (45, 80)])
def test_ssim_is_torchmetrics_ssim(shape: tuple[int, int]) -> None:
    """The field's SSIM (torchmetrics, as papers report it), on images near and far from each other."""
    rng = np.random.default_rng(shape[0])
    truth = rng.random((*shape, 3))
    smooth = np.cumsum(rng.normal(0, 0.02, (*shape, 3)), axis=1) % 1.0  # structure, not only noise
    for prediction in (np.clip(truth + rng.normal(0, 0.05, truth.shape), 0, 1), smooth, np.zeros_like(truth)):
        reference = structural_similarity_index_measure(
            *(torch.as_tensor(image).permute(2, 0, 1)[None] for image in (prediction, truth)), data_range=1.0)
        assert ssim(prediction, truth) == pytest.approx(float(reference), abs=1e-9)


def test_depth_mae_counts_missing_predictions() -> None:
    truth = np.array([[1.0, 2.0], [0.0, 3.0]])
    prediction = np.array([[1.5, np.nan], [5.0, 3.0]])
    assert depth_mae(prediction, truth) == pytest.approx((0.5 + 2.0 + 0.0) / 3)
