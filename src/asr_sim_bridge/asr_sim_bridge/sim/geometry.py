"""Axis-aligned boxes of the simulated scenes (camera geometry lives in asr_common.geometry)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class Box(NamedTuple):
    """Axis-aligned box, world metres."""

    low: np.ndarray
    high: np.ndarray

    def contains(self, points: np.ndarray, *, margin: float = 0.0) -> np.ndarray:
        """Which of the (N, 3) points lie inside the box shrunk by ``margin``."""
        return np.all((points >= self.low + margin) & (points <= self.high - margin), axis=-1)

    @property
    def centre(self) -> np.ndarray:
        return (self.low + self.high) / 2.0
