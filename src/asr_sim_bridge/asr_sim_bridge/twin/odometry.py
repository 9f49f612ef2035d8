"""The base's odometry at its own rate, sampled along the camera's true motion between two frames.

A step of the simulated robot goes from one frame's camera pose through the path's corners to
the next; the base runs along it at even speed, turning evenly. Samples fall on a fixed clock
(``rate`` Hz of sim time, off by a phase so that they never share a frame's stamp), so a frame's
pose always lies between two samples and a TF reader has to interpolate, as on a real robot.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from asr_common.camera_mount import Mount, base_in_map
from asr_common.geometry import Pose

PHASE = 0.37  # of a sample period: the clock's offset from the sim's whole seconds


class Sample(NamedTuple):
    """The base's true pose in the map at a sim time."""

    seconds: float
    base: Pose
    standing: bool = False  # a base at rest: no twist


def along(start: Pose, end: Pose, corners: list[np.ndarray], fraction: float) -> Pose:
    """The camera pose ``fraction`` of the way along start -> corners -> end (arc length), rotation by slerp."""
    chain = np.array([start.position, *corners, end.position], float)
    lengths = np.linalg.norm(np.diff(chain, axis=0), axis=1)
    total = float(lengths.sum())
    rotation = Slerp([0.0, 1.0], Rotation.from_matrix([start.rotation, end.rotation]))([fraction]).as_matrix()[0]
    if total < 1e-12:
        return Pose(rotation, chain[-1].copy())
    target, walked = fraction * total, 0.0
    for k, length in enumerate(lengths):
        if walked + length >= target or k == len(lengths) - 1:
            u = 0.0 if length < 1e-12 else min(1.0, (target - walked) / length)
            return Pose(rotation, chain[k] + u * (chain[k + 1] - chain[k]))
        walked += length
    raise AssertionError('unreachable')


class OdometryClock:
    """Sample times of an odometry publishing at ``rate`` Hz, and the samples of each step."""

    def __init__(self, *, rate: float, mount: Mount) -> None:
        if not rate > 0:
            raise ValueError(f'the odometry rate must be above 0 Hz, not {rate}')
        self.period = 1.0 / rate
        self.mount = mount
        self.last = -np.inf  # sim time of the last sample given

    def _times(self, after: float, until: float) -> list[float]:
        first = np.floor(after / self.period - PHASE) + 1
        times = (np.arange(first, np.floor(until / self.period - PHASE) + 1) + PHASE) * self.period
        return [float(t) for t in times if after < t <= until]

    def step(self, *, start: Pose, end: Pose, corners: list[np.ndarray], t0: float, t1: float) -> list[Sample]:
        """Samples of a step taken from ``t0`` (at ``start``) to ``t1`` (at ``end``)."""
        after = max(self.last, t0)
        samples = [Sample(t, base_in_map(along(start, end, corners, (t - t0) / (t1 - t0)), self.mount))
                   for t in self._times(after, t1)] if t1 > t0 else []
        if samples:
            self.last = samples[-1].seconds
        return samples

    def standing(self, *, pose: Pose, t0: float, t1: float) -> list[Sample]:
        """Samples of a base standing at ``pose`` from ``t0`` to ``t1`` (a real base's odometry goes on at rest)."""
        samples = [Sample(t, base_in_map(pose, self.mount), standing=True) for t in self._times(max(self.last, t0), t1)]
        if samples:
            self.last = samples[-1].seconds
        return samples

    def at_rest(self, *, pose: Pose, seconds: float) -> list[Sample]:
        """The sample of a base standing at ``pose`` at ``seconds`` (one per stop: a frame there then has a
        sample at its stamp, the stop's, and the next step starts from it)."""
        if seconds <= self.last:
            return []
        self.last = seconds
        return [Sample(seconds, base_in_map(pose, self.mount), standing=True)]
