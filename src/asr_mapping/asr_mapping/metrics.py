"""Image metrics of a rendered view against a reference: PSNR, SSIM and depth MAE.

The refinement scores held-out frames with them, and the experiments package scores novel views.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter


def psnr(prediction: np.ndarray, truth: np.ndarray) -> float:
    """Peak signal-to-noise ratio of images in [0, 1]."""
    mse = float(np.mean((prediction.astype(np.float64) - truth) ** 2))
    return float('inf') if mse == 0 else 10.0 * np.log10(1.0 / mse)


def ssim(prediction: np.ndarray, truth: np.ndarray, *, sigma: float = 1.5) -> float:
    """Structural similarity of (H, W, 3) images in [0, 1], Gaussian window, averaged over channels."""
    c1, c2 = 0.01**2, 0.03**2
    values = []
    for channel in range(prediction.shape[-1]):
        x, y = prediction[..., channel].astype(np.float64), truth[..., channel].astype(np.float64)
        mx, my = gaussian_filter(x, sigma), gaussian_filter(y, sigma)
        vx = gaussian_filter(x * x, sigma) - mx * mx
        vy = gaussian_filter(y * y, sigma) - my * my
        cov = gaussian_filter(x * y, sigma) - mx * my
        values.append(((2 * mx * my + c1) * (2 * cov + c2) / ((mx**2 + my**2 + c1) * (vx + vy + c2))).mean())
    return float(np.mean(values))


def depth_mae(prediction: np.ndarray, truth: np.ndarray) -> float:
    """Mean absolute depth error (metres) where the truth is valid; a missing prediction counts as 0 m."""
    valid = truth > 0
    return (float(np.abs(np.where(np.isfinite(prediction), prediction, 0.0)[valid] - truth[valid]).mean())
            if valid.any() else 0.0)
