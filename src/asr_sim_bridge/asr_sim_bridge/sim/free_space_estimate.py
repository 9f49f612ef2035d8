"""Free space of a mesh scene: voxels clear of the surface and connected to the start, bounded in memory.

The grid covers the mesh's extent plus ``OPEN_MARGIN`` of air around and above it (a site
without walls or a ceiling ends there), or only the ``bounds`` box of it. A grid finer
than ``MAX_VOXELS`` is coarsened, and the estimate says so. Distances are queried per
block of voxels first, and per voxel only in the blocks near the surface, so the open
air of a building site costs little.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import open3d as o3d
from scipy import ndimage

from asr_common.errors import SceneError
from asr_sim_bridge.sim.geometry import Box
from asr_sim_bridge.sim.scene import FreeSpace, ray_caster

MAX_VOXELS = 1 << 25  # 32 MiB of bool per grid; 33.5 million distance queries at most
OPEN_MARGIN = 1.0  # metres of air beside and above the mesh
_BLOCK = 4  # voxels along each side of a coarse distance block
_BATCH = 1 << 20  # points per RaycastingScene.compute_distance call
_WALL_MARGIN = 1e-4  # of a voxel: a wall lying exactly on a voxel face still blocks


class Grid(NamedTuple):
    """A voxel grid: the corner of voxel (0, 0, 0), the voxel size and the voxel counts."""

    origin: np.ndarray
    resolution: float
    shape: tuple[int, int, int]

    def centre(self) -> np.ndarray:
        return self.origin + np.array(self.shape) * self.resolution / 2.0


class Estimate(NamedTuple):
    """The estimated free space, the start used and what the estimate changed of the settings."""

    free_space: FreeSpace
    start: np.ndarray
    notes: tuple[str, ...]


def _voxel_count(size: np.ndarray, resolution: float) -> int:
    return int(np.prod(np.maximum(1, np.ceil(size / resolution - 1e-9)), dtype=np.float64))


def free_space_grid(extent: Box, *, resolution: float, bounds: Box | None = None,
                    name: str = 'mesh') -> tuple[Grid, tuple[str, ...]]:
    """The grid over ``extent`` plus the open margin (within ``bounds``), coarsened to MAX_VOXELS."""
    if not (np.isfinite(resolution) and resolution > 0.0):
        raise SceneError(f'free_space_resolution must be a positive number of metres, not {resolution!r}.')
    low = np.asarray(extent.low, float) - [OPEN_MARGIN, OPEN_MARGIN, 0.0]
    high = np.asarray(extent.high, float) + OPEN_MARGIN
    if bounds is not None:
        low, high = np.maximum(low, bounds.low), np.minimum(high, bounds.high)
        if np.any(high <= low):
            raise SceneError(f"bounds {_box_text(bounds)} do not overlap mesh file '{name}', whose extent is "
                             f'{_box_text(extent)}.')
    size, notes = high - low, []
    chosen = float(resolution)
    if _voxel_count(size, chosen) > MAX_VOXELS:
        chosen = float(np.ceil(chosen * (_voxel_count(size, chosen) / MAX_VOXELS) ** (1 / 3) * 100) / 100)
        while _voxel_count(size, chosen) > MAX_VOXELS:
            chosen += 0.01
        notes.append(f"free_space_resolution {resolution:g} m would give {_voxel_count(size, resolution):,} voxels "
                     f"over {size[0]:.0f} x {size[1]:.0f} x {size[2]:.0f} m of '{name}'; using {chosen:.2f} m "
                     f'(at most {MAX_VOXELS:,} voxels); give bounds to keep a finer grid over a part.')
    shape = tuple(int(n) for n in np.maximum(1, np.ceil(size / chosen - 1e-9)))
    return Grid(low, chosen, shape), tuple(notes)


def _box_text(box: Box) -> str:
    low, high = (', '.join(f'{v:g}' for v in corner) for corner in (box.low, box.high))
    return f'({low}) .. ({high})'


def _block_centres(grid: Grid, *, step: int) -> list[np.ndarray]:
    """Centres of the blocks of ``step`` voxels along each axis (the last block may overhang the grid)."""
    return [grid.origin[a] + (np.arange(-(-n // step)) * step + step / 2) * grid.resolution
            for a, n in enumerate(grid.shape)]


def clear_voxels(mesh: o3d.geometry.TriangleMesh, grid: Grid) -> np.ndarray:
    """Which voxel centres lie more than half a voxel from the surface (nx, ny, nz)."""
    caster = ray_caster(mesh)

    def distance(points: np.ndarray) -> np.ndarray:
        parts = [caster.compute_distance(o3d.core.Tensor(points[i:i + _BATCH].astype(np.float32))).numpy()
                 for i in range(0, len(points), _BATCH)]
        return np.concatenate(parts) if parts else np.zeros(0, np.float32)

    threshold = grid.resolution * (0.5 + _WALL_MARGIN)
    spread = np.sqrt(3.0) * (_BLOCK - 1) * grid.resolution / 2  # block centre to its farthest voxel centre
    blocks = tuple(-(-n // _BLOCK) for n in grid.shape)
    xs, ys, zs = _block_centres(grid, step=_BLOCK)
    clear = np.ones(tuple(b * _BLOCK for b in blocks), dtype=bool)
    offsets = np.stack(np.meshgrid(*[np.arange(_BLOCK)] * 3, indexing='ij'), axis=-1).reshape(-1, 3)
    rows = max(1, _BATCH // (blocks[1] * blocks[2]))
    for first in range(0, blocks[0], rows):
        slab = np.stack(np.meshgrid(xs[first:first + rows], ys, zs, indexing='ij'), axis=-1).reshape(-1, 3)
        near = np.argwhere((distance(slab) <= threshold + spread).reshape(-1, blocks[1], blocks[2]))
        near[:, 0] += first
        for start in range(0, len(near), _BATCH // len(offsets)):
            voxels = (near[start:start + _BATCH // len(offsets), None, :] * _BLOCK + offsets).reshape(-1, 3)
            centres = grid.origin + (voxels + 0.5) * grid.resolution
            clear[tuple(voxels.T)] = distance(centres) > threshold
    return clear[:grid.shape[0], :grid.shape[1], :grid.shape[2]]


def _ground_spots(clear: np.ndarray, grid: Grid, *, height: float) -> np.ndarray:
    """Clear voxels (K, 3) about ``height`` above the lowest surface of their column: where a camera stands."""
    blocked = ~clear
    has_floor = blocked.any(axis=2)
    above = np.argmax(blocked, axis=2) + max(1, int(round(height / grid.resolution)))
    columns = np.argwhere(has_floor & (above < grid.shape[2]))
    spots = np.column_stack([columns, above[tuple(columns.T)]])
    return spots[clear[tuple(spots.T)]] if len(spots) else spots.reshape(0, 3)


def default_start_voxel(clear: np.ndarray, labels: np.ndarray, grid: Grid, *, height: float,
                        name: str) -> np.ndarray:
    """A clear spot ``height`` above the ground near the centre, in the largest region holding such spots
    (not inside a closed cabinet); else the largest region's voxel nearest the centre."""
    spots = _ground_spots(clear, grid, height=height)
    planar = 2 if len(spots) else 3
    if not len(spots):
        if not clear.any():
            raise SceneError(f"Mesh file '{name}' has no free space at resolution {grid.resolution:g} m.")
        largest = np.flatnonzero(labels == np.argmax(np.bincount(labels.ravel())[1:]) + 1)
        spots = np.column_stack(np.unravel_index(largest[::max(1, len(largest) // _BATCH)], labels.shape))
    spot_labels = labels[tuple(spots.T)]
    sizes = np.bincount(labels.ravel())
    spots = spots[spot_labels == spot_labels[np.argmax(sizes[spot_labels])]]
    centres = grid.origin + (spots + 0.5) * grid.resolution
    return spots[np.argmin(np.linalg.norm((centres - grid.centre())[:, :planar], axis=1))]


def _start_voxel(start: np.ndarray, clear: np.ndarray, grid: Grid, *, name: str) -> np.ndarray:
    """The voxel of a given start position, which must be clear of the surface."""
    where = f"Start position ({start[0]:g}, {start[1]:g}, {start[2]:g}) of mesh file '{name}'"
    index = np.floor((start - grid.origin) / grid.resolution).astype(np.int64)
    if np.any(index < 0) or np.any(index >= np.array(grid.shape)):
        raise SceneError(f'{where} is not in free space: it lies outside the free-space grid (the mesh extent '
                         f'plus {OPEN_MARGIN:g} m, within the bounds).')
    if not clear[tuple(index)]:
        raise SceneError(f'{where} is not in free space: it is within {grid.resolution / 2:g} m of the surface.')
    return index


def estimate_free_space(mesh: o3d.geometry.TriangleMesh, *, resolution: float, start_position=None,
                        bounds: Box | None = None, start_height: float = 1.2, name: str = 'mesh') -> Estimate:
    """Voxels clear of the surface by resolution/2 and 6-connected to the start; the start; notes.

    Estimated (``exact=False``): holes in the mesh let free space leak, and the grid
    ends at the margin or the bounds. The default start is ``start_height`` above the
    ground near the centre of the grid.
    """
    vertices = np.asarray(mesh.vertices)
    grid, notes = free_space_grid(Box(vertices.min(axis=0), vertices.max(axis=0)), resolution=resolution,
                                  bounds=bounds, name=name)
    clear = clear_voxels(mesh, grid)
    labels, _ = ndimage.label(clear, structure=ndimage.generate_binary_structure(3, 1))
    if start_position is None:
        index = default_start_voxel(clear, labels, grid, height=start_height, name=name)
        start = grid.origin + (index + 0.5) * grid.resolution
    else:
        start = np.asarray(start_position, dtype=float).ravel()
        if start.shape != (3,) or not np.isfinite(start).all():
            raise SceneError(f'start_position must be three finite numbers (x, y, z), not {start_position!r}.')
        index = _start_voxel(start, clear, grid, name=name)
    free = labels == labels[tuple(index)]
    del labels
    return Estimate(FreeSpace(origin=grid.origin, resolution=grid.resolution, free=free, exact=False), start,
                    tuple(notes))
