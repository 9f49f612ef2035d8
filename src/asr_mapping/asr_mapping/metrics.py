"""Image metrics of a rendered view against a reference: PSNR, SSIM and depth MAE.

The refinement scores held-out frames with them, and the experiments package scores novel views.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter

SSIM_SIGMA = 1.5  # the Gaussian window's, as in torchmetrics and 3DGS


def psnr(prediction: np.ndarray, truth: np.ndarray) -> float:
    """Peak signal-to-noise ratio of images in [0, 1]."""
    mse = float(np.mean((prediction.astype(np.float64) - truth) ** 2))
    return float('inf') if mse == 0 else 10.0 * np.log10(1.0 / mse)


def ssim(prediction: np.ndarray, truth: np.ndarray) -> float:
    """Structural similarity of (H, W, 3) images in [0, 1], as torchmetrics computes it, averaged over channels.

    An 11x11 Gaussian window (sigma 1.5, cut at 3.5 sigma), mirrored borders, variances clipped at 0
    and the mean over the whole image: the figures compare with papers that use torchmetrics.
    """
    c1, c2 = 0.01**2, 0.03**2

    def window(image: np.ndarray) -> np.ndarray:
        return gaussian_filter(image, SSIM_SIGMA, truncate=3.5, mode='mirror')
    values = []
    for channel in range(prediction.shape[-1]):
        x, y = prediction[..., channel].astype(np.float64), truth[..., channel].astype(np.float64)
        mx, my = window(x), window(y)
        vx = np.maximum(window(x * x) - mx * mx, 0.0)
        vy = np.maximum(window(y * y) - my * my, 0.0)
        cov = window(x * y) - mx * my
        values.append(((2 * mx * my + c1) * (2 * cov + c2) / ((mx**2 + my**2 + c1) * (vx + vy + c2))).mean())
    return float(np.mean(values))


def depth_mae(prediction: np.ndarray, truth: np.ndarray) -> float:
    """Mean absolute depth error (metres) where the truth is valid; a missing prediction counts as 0 m."""
    valid = truth > 0
    return (float(np.abs(np.where(np.isfinite(prediction), prediction, 0.0)[valid] - truth[valid]).mean())
            if valid.any() else 0.0)
