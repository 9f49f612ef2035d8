"""Synthetic RGB-D frames for the demo publisher and the benchmarks (until the simulator exists).

A textured, slowly rotating plane seen by a pinhole camera: colour with
high-frequency pattern and noise, depth in metres, exact by construction.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from asr_common.geometry import Intrinsics


class RgbdFrame(NamedTuple):
    """One synthetic frame: colour (H, W, 3) uint8 and depth (H, W) float32 metres."""

    rgb: np.ndarray
    depth: np.ndarray


def synthetic_frames(intrinsics: Intrinsics, *, count: int, seed: int = 0) -> list[RgbdFrame]:
    """``count`` distinct frames of a tilted textured plane 1.5-3 m away."""
    rng = np.random.default_rng(seed)
    u, v = np.meshgrid(np.arange(intrinsics.width), np.arange(intrinsics.height))
    x = (u - intrinsics.cx) / intrinsics.fx
    y = (v - intrinsics.cy) / intrinsics.fy
    frames = []
    for k in range(count):
        tilt = 0.4 * np.sin(2 * np.pi * k / max(count, 1))
        depth = (2.2 / (1.0 + tilt * x + 0.2 * y)).clip(0.5, 3.8).astype(np.float32)
        checker = ((np.floor(x * depth * 8) + np.floor(y * depth * 8)) % 2).astype(np.float32)
        base = np.stack([checker, 1.0 - checker, 0.5 * np.ones_like(checker)], axis=-1)
        noise = rng.normal(0.0, 0.08, size=base.shape)
        rgb = (255 * np.clip(0.7 * base + 0.3 * noise + 0.15, 0, 1)).astype(np.uint8)
        frames.append(RgbdFrame(rgb, depth))
    return frames
