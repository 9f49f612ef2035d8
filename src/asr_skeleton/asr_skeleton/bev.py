"""The bird's-eye-view image of the current map: a fixed-size multi-channel top-down raster.

The square image covers the known map's x-y extent (plus a margin) at one resolution
for both axes; pixel (row, col) covers origin + (col, row) x resolution. Channels, each
in [0, 1]:

- known, free, occupied: share of the column's voxels in that state;
- height: top of the highest occupied voxel over the map's height;
- frontier, low_confidence: frontier voxels and low-confidence Gaussians per column,
  over the column's voxel count;
- visited: 1 where the robot's trail passed;
- red, green, blue: an orthographic top-down render of the Gaussians below
  ``ceiling_cut`` metres under the map's top (the ceiling would hide everything),
  the topmost opaque one per pixel.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.ndimage import maximum_filter

from asr_common.map_layout import VoxelState

CHANNELS = ('known', 'free', 'occupied', 'height', 'frontier', 'low_confidence', 'visited', 'red', 'green', 'blue')


class Bev(NamedTuple):
    """Channels (C, H, W), their names, metres per pixel and the map-frame x-y of pixel (0, 0)'s lower corner."""

    data: np.ndarray
    channels: tuple[str, ...]
    resolution: float
    origin: np.ndarray  # (2,)


class GaussianColumns(NamedTuple):
    """The Gaussians' fields the BEV needs."""

    means: np.ndarray  # (N, 3)
    colours: np.ndarray  # (N, 3) in [0, 1]
    opacities: np.ndarray  # (N,)
    confidences: np.ndarray  # (N,)


def _pixels(points: np.ndarray, origin: np.ndarray, resolution: float, size: int) -> tuple[np.ndarray, np.ndarray]:
    cols = np.floor((points[:, 0] - origin[0]) / resolution).astype(np.int64)
    rows = np.floor((points[:, 1] - origin[1]) / resolution).astype(np.int64)
    inside = (rows >= 0) & (rows < size) & (cols >= 0) & (cols < size)
    return rows * size + cols, inside


def bev_image(states: np.ndarray, frontier: np.ndarray, *, voxel_origin: np.ndarray, voxel_resolution: float,
              gaussians: GaussianColumns, trail: np.ndarray, size: int = 128, margin: float = 0.5,
              ceiling_cut: float = 0.4, low_confidence: float = 0.3) -> Bev:
    """The BEV of a voxel grid (VoxelState per voxel, frontier mask), the Gaussians and the robot's trail."""
    known = states != VoxelState.UNKNOWN
    data = np.zeros((len(CHANNELS), size * size))
    if not known.any():
        return Bev(data.reshape(len(CHANNELS), size, size), CHANNELS, 1.0, np.asarray(voxel_origin[:2], float))
    cells = np.argwhere(known)
    low = voxel_origin + cells.min(axis=0) * voxel_resolution
    high = voxel_origin + (cells.max(axis=0) + 1) * voxel_resolution
    extent = float(np.max(high[:2] - low[:2])) + 2 * margin
    resolution = extent / size
    origin = (low[:2] + high[:2]) / 2 - extent / 2
    z_low, z_high = low[2], max(high[2], low[2] + 1e-6)
    depth = states.shape[2]

    def column_share(mask: np.ndarray) -> np.ndarray:
        cells = np.argwhere(mask)
        centres = voxel_origin + (cells + 0.5) * voxel_resolution
        pixel, inside = _pixels(centres, origin, resolution, size)
        return np.bincount(pixel[inside], minlength=size * size).astype(float) / depth

    channel = dict(zip(CHANNELS, range(len(CHANNELS))))
    data[channel['known']] = column_share(known)
    data[channel['free']] = column_share(states == VoxelState.FREE)
    data[channel['occupied']] = column_share(states == VoxelState.OCCUPIED)
    data[channel['frontier']] = column_share(frontier)
    occupied = np.argwhere(states == VoxelState.OCCUPIED)
    if len(occupied):
        tops = voxel_origin[2] + (occupied[:, 2] + 1) * voxel_resolution
        pixel, inside = _pixels(voxel_origin + (occupied + 0.5) * voxel_resolution, origin, resolution, size)
        np.maximum.at(data[channel['height']], pixel[inside], (tops[inside] - z_low) / (z_high - z_low))
    _gaussian_channels(data, channel, gaussians, origin, resolution, size, cut=z_high - ceiling_cut,
                       low_confidence=low_confidence, depth=depth)
    if len(trail):
        pixel, inside = _pixels(np.asarray(trail, float), origin, resolution, size)
        data[channel['visited'], pixel[inside]] = 1.0
    _fill_voxel_gaps(data, channel, voxel_resolution / resolution)
    return Bev(np.clip(data, 0.0, 1.0).reshape(len(CHANNELS), size, size), CHANNELS, resolution, origin)


def _gaussian_channels(data, channel, g: GaussianColumns, origin, resolution, size, *, cut, low_confidence,
                       depth) -> None:
    if not len(g.means):
        return
    pixel, inside = _pixels(g.means, origin, resolution, size)
    weak = inside & (g.confidences < low_confidence) & (g.opacities > 0.5)
    data[channel['low_confidence']] = np.minimum(
        np.bincount(pixel[weak], minlength=size * size) / max(depth, 1) / 10, 1)
    below = np.flatnonzero(inside & (g.means[:, 2] < cut) & (g.opacities > 0.5))
    if not len(below):
        return
    order = below[np.argsort(g.means[below, 2])]  # lowest first, so that the topmost is written last
    for k, name in enumerate(('red', 'green', 'blue')):
        data[channel[name], pixel[order]] = g.colours[order, k]


def _fill_voxel_gaps(data: np.ndarray, channel: dict[str, int], voxel_pixels: float) -> None:
    """Voxel channels are counted at voxel centres; spread them over the pixels a voxel covers."""
    reach = int(np.ceil(voxel_pixels / 2)) - 1
    if reach < 1:
        return
    size = int(np.sqrt(data.shape[1]))
    for name in ('known', 'free', 'occupied', 'height', 'frontier'):
        image = data[channel[name]].reshape(size, size)
        data[channel[name]] = maximum_filter(image, size=2 * reach + 1).reshape(-1)
