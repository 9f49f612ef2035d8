"""Log-odds voxel occupancy from depth frames, with frontiers, and bounds that grow with what is seen.

Rays are integrated vectorised: valid pixels about 0.26 degrees apart mark their end
voxels as hit, a subsample of the rays about 1 degree apart marks the voxels it passes
as missed (at 512 pixels over 60 degrees, every 2nd and every 8th pixel: 7 cm apart
at 4 m, well inside a 0.3 m voxel), and each voxel is updated at most once per frame.
The strides follow the focal length, so a small image carves free space as densely as
a large one (a fixed stride of 8 left a 64-pixel image 64 rays, and free space full of
unknown holes that looked like frontiers). Each voxel counts the frames that observed it.
The grid grows when a frame sees beyond it; nothing about the scene is known in advance.

A pixel with no return (0) tells where no surface lies within the sensor's range: with
``no_return_range`` the unknown voxels its ray passes before that range (up to the first
occupied voxel) are marked ``looked_through``. They stay unknown, so nothing plans through
them, but a view scored against the map takes them as seen empty: a door onto a room
beyond the range otherwise kept "unknown space" in view, and the robot went back to look
at it again and again (100 frames on two_storey without new surface).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy import ndimage

from asr_common.geometry import Intrinsics
from asr_common.map_layout import VoxelState


class LogOdds(NamedTuple):
    """Sensor model and clamping of the log-odds occupancy."""

    hit: float = 0.85
    miss: float = -0.4
    minimum: float = -2.0
    maximum: float = 3.5
    occupied_above: float = 0.0


RAY_SPACING = 1 / 55.0  # radians between free-space rays (8 pixels at the sim camera's 512 x 512)
HIT_SPACING = 1 / 220.0  # radians between end points marked as hit (2 pixels there)


def stride(fx: float, spacing: float) -> int:
    """Pixels between samples ``spacing`` radians apart at focal length ``fx`` (at least 1)."""
    return max(1, int(round(fx * spacing)))


def pixel_points(depth: np.ndarray, intrinsics: Intrinsics, rotation: np.ndarray, position: np.ndarray,
                 rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """World points (N, 3) of the depth image's pixels (rows, cols), depth along the optical axis."""
    z = depth[rows, cols].astype(np.float64)
    camera = np.stack([(cols - intrinsics.cx) / intrinsics.fx * z, (rows - intrinsics.cy) / intrinsics.fy * z, z], 1)
    return camera @ rotation.T + position


class IntegrationStats(NamedTuple):
    """Voxels touched by one frame."""

    hit: int
    missed: int
    grew: bool


_NEIGHBOURS_6 = ndimage.generate_binary_structure(3, 1)


class VoxelMap:
    """A dense, growing log-odds grid; ``origin`` is the corner of voxel (0, 0, 0)."""

    def __init__(self, *, resolution: float = 0.3, log_odds: LogOdds = LogOdds(), margin: int = 2) -> None:
        self.resolution = resolution
        self.model = log_odds
        self._margin = margin
        self.origin = np.zeros(3)
        self.log_odds = np.zeros((0, 0, 0), dtype=np.float32)
        self.observed = np.zeros((0, 0, 0), dtype=bool)
        self.views = np.zeros((0, 0, 0), dtype=np.uint16)  # frames that observed each voxel
        self.looked_through = np.zeros((0, 0, 0), dtype=bool)  # unknown, but a ray with no return passed it

    @property
    def shape(self) -> tuple[int, int, int]:
        return self.log_odds.shape

    def index_of(self, points: np.ndarray) -> np.ndarray:
        """Voxel indices (N, 3) of world points."""
        return np.floor((points - self.origin) / self.resolution).astype(np.int64)

    def centres(self, indices: np.ndarray) -> np.ndarray:
        """World centres (N, 3) of voxel indices."""
        return self.origin + (np.asarray(indices) + 0.5) * self.resolution

    def states(self) -> np.ndarray:
        """VoxelState per voxel (uint8 array of the grid's shape)."""
        states = np.full(self.shape, VoxelState.UNKNOWN, dtype=np.uint8)
        states[self.observed] = VoxelState.FREE
        states[self.observed & (self.log_odds > self.model.occupied_above)] = VoxelState.OCCUPIED
        return states

    def frontiers(self) -> np.ndarray:
        """Indices (N, 3) of free voxels next to an unknown one (outside the grid is unknown)."""
        states = self.states()
        unknown = np.pad(states == VoxelState.UNKNOWN, 1, constant_values=True)
        near_unknown = ndimage.binary_dilation(unknown, structure=_NEIGHBOURS_6)[1:-1, 1:-1, 1:-1]
        return np.argwhere((states == VoxelState.FREE) & near_unknown)

    def integrate(
        self, depth: np.ndarray, intrinsics: Intrinsics, rotation: np.ndarray, position: np.ndarray, *,
        ray_stride: int | None = None, hit_stride: int | None = None, no_return_range: float | None = None,
    ) -> IntegrationStats:
        """Fuse one depth frame (metres along the optical axis, 0 = no return) taken from a camera pose.

        The strides default to ``RAY_SPACING`` and ``HIT_SPACING`` at the camera's focal length;
        ``no_return_range`` is the sensor's depth range (None: pixels with no return teach nothing).
        """
        ray_stride = ray_stride or stride(intrinsics.fx, RAY_SPACING)
        hit_stride = hit_stride or stride(intrinsics.fx, HIT_SPACING)
        rows, cols = np.nonzero(depth[::hit_stride, ::hit_stride] > 0)
        rows, cols = rows * hit_stride, cols * hit_stride
        ends = pixel_points(depth, intrinsics, rotation, position, rows, cols)
        ray_rows, ray_cols = np.nonzero(depth[::ray_stride, ::ray_stride] > 0)
        ray_ends = pixel_points(depth, intrinsics, rotation, position, ray_rows * ray_stride, ray_cols * ray_stride)
        blind = np.zeros((0, 3))  # where the rays of pixels with no return reach the sensor's range
        if no_return_range is not None:
            blind_rows, blind_cols = np.nonzero(depth[::ray_stride, ::ray_stride] <= 0)
            blind = pixel_points(np.full(depth.shape, no_return_range), intrinsics, rotation, position,
                                 blind_rows * ray_stride, blind_cols * ray_stride)
        grew = self._cover(np.vstack([ends, blind, position[None]]))
        hit = np.zeros(self.shape, dtype=bool)
        hit[tuple(self.index_of(ends).T)] = True
        missed = np.zeros(self.shape, dtype=bool)
        if len(ray_ends):
            missed[tuple(self.index_of(self._ray_samples(position, ray_ends)).T)] = True
        missed &= ~hit
        self.log_odds[missed] += self.model.miss
        self.log_odds[hit] += self.model.hit
        np.clip(self.log_odds, self.model.minimum, self.model.maximum, out=self.log_odds)
        self.observed |= hit | missed
        seen = hit | missed
        self.views[seen] = np.minimum(self.views[seen].astype(np.int64) + 1, np.iinfo(np.uint16).max)
        if len(blind):
            self._look_through(position, blind)
        return IntegrationStats(int(hit.sum()), int(missed.sum()), grew)

    def _look_through(self, origin: np.ndarray, ends: np.ndarray) -> None:
        """Mark the unknown voxels that rays from ``origin`` to ``ends`` pass, each up to its first occupied voxel."""
        steps = int(np.ceil(np.linalg.norm(ends - origin, axis=1).max() / (self.resolution / 2)))
        t = np.arange(steps) / steps
        samples = origin + (ends - origin)[:, None, :] * t[None, :, None]  # (rays, steps, 3)
        index = self.index_of(samples.reshape(-1, 3)).reshape(samples.shape)
        states = self.states()[tuple(np.moveaxis(index, -1, 0))]
        occupied = states == VoxelState.OCCUPIED
        stop = np.where(occupied.any(-1), occupied.argmax(-1), len(t))
        before = np.arange(len(t))[None, :] < stop[:, None]
        marked = index[before & (states == VoxelState.UNKNOWN)]
        self.looked_through[tuple(marked.T)] = True

    def _ray_samples(self, origin: np.ndarray, ends: np.ndarray) -> np.ndarray:
        """Points every half voxel from ``origin`` to just before each end voxel (float32)."""
        offsets = (ends - origin).astype(np.float32)
        lengths = np.linalg.norm(offsets, axis=1)
        step = np.float32(self.resolution / 2)
        t = np.arange(0.0, lengths.max() + step, step, dtype=np.float32)
        keep = t[None, :] < (lengths[:, None] - step)
        directions = offsets / np.maximum(lengths, 1e-9)[:, None]
        samples = origin.astype(np.float32) + directions[:, None, :] * t[None, :, None]
        return samples[keep]

    def _cover(self, points: np.ndarray) -> bool:
        """Grow the grid (keeping its contents) so that it holds ``points`` with a margin."""
        low = np.floor(points.min(axis=0) / self.resolution) - self._margin
        high = np.ceil(points.max(axis=0) / self.resolution) + self._margin
        if self.log_odds.size:
            old_low = np.round(self.origin / self.resolution)
            old_high = old_low + np.array(self.shape)
            if np.all(low >= old_low) and np.all(high <= old_high):
                return False
            low, high = np.minimum(low, old_low), np.maximum(high, old_high)
        shape = (high - low).astype(int)
        log_odds = np.zeros(shape, dtype=np.float32)
        observed = np.zeros(shape, dtype=bool)
        views = np.zeros(shape, dtype=np.uint16)
        looked_through = np.zeros(shape, dtype=bool)
        if self.log_odds.size:
            at = (old_low - low).astype(int)
            region = tuple(slice(a, a + s) for a, s in zip(at, self.shape))
            log_odds[region], observed[region], views[region] = self.log_odds, self.observed, self.views
            looked_through[region] = self.looked_through
        self.origin = low * self.resolution
        self.log_odds, self.observed, self.views, self.looked_through = log_odds, observed, views, looked_through
        return True
