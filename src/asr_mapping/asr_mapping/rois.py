"""Regions of interest (ActiveGS): frontier voxels, and voxels holding several opaque low-confidence surfels.

A low-confidence ROI is a voxel with more than ``min_surfels`` surfels of opacity
above ``opacity`` and confidence below ``confidence`` that touches free space; its
normal is the mean normal of those surfels. One whose voxel ``max_views`` frames have
already observed is retired: the mapper spawns new, unseen surfels wherever a frame shows
a gap, so without it some ROI is always in view and holds the robot where it has looked
most (ActiveGS's confidence rises with views; ours resets with every spawned surfel).
A frontier ROI's normal is the mean direction to its free neighbours.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from asr_common.map_layout import RoiKind, VoxelState
from asr_mapping.voxels import VoxelMap

_STEPS = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]])


class Rois(NamedTuple):
    """ROI voxels (indices into the voxel grid), their unit normals and kinds; row k has id k."""

    indices: np.ndarray  # (M, 3)
    normals: np.ndarray  # (M, 3)
    kinds: np.ndarray  # (M,) RoiKind


def _neighbour_states(states: np.ndarray, indices: np.ndarray) -> np.ndarray:
    """States (M, 6) of the 6 neighbours of each voxel; outside the grid is UNKNOWN."""
    shape = np.array(states.shape)
    result = np.full((len(indices), 6), VoxelState.UNKNOWN, dtype=np.uint8)
    for k, step in enumerate(_STEPS):
        n = indices + step
        inside = np.all((n >= 0) & (n < shape), axis=1)
        result[inside, k] = states[tuple(n[inside].T)]
    return result


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=1, keepdims=True), 1e-9)


def regions_of_interest(voxels: VoxelMap, *, means: np.ndarray, normals: np.ndarray, opacities: np.ndarray,
                        confidences: np.ndarray, min_surfels: int = 5, opacity: float = 0.7,
                        confidence: float = 0.3, max_views: int = 5) -> Rois:
    """Frontier and low-confidence ROIs of the current maps (surfel fields as numpy arrays)."""
    states = voxels.states()
    frontier = voxels.frontiers()
    free_dirs = (_neighbour_states(states, frontier) == VoxelState.FREE).astype(float) @ _STEPS
    frontier_normals = _unit(free_dirs)
    weak = (opacities > opacity) & (confidences < confidence)
    cells = voxels.index_of(means[weak]) if weak.any() else np.zeros((0, 3), dtype=np.int64)
    inside = np.all((cells >= 0) & (cells < np.array(states.shape)), axis=1)
    cells, weak_normals = cells[inside], normals[weak][inside]
    # Voxels as flat (C-order) indices: they sort as the rows (i, j, k) do, and far faster.
    flat, inverse, counts = np.unique(np.ravel_multi_index(tuple(cells.T), states.shape), return_inverse=True,
                                      return_counts=True)
    unique = np.stack(np.unravel_index(flat, states.shape), axis=1)
    crowded = counts > min_surfels
    touches_free = ((_neighbour_states(states, unique) == VoxelState.FREE).any(axis=1) if len(unique)
                    else np.zeros(0, bool))
    fresh = voxels.views[tuple(unique.T)] < max_views if len(unique) else np.zeros(0, bool)
    chosen = crowded & touches_free & fresh
    sums = np.stack([np.bincount(inverse, weights=weak_normals[:, axis], minlength=len(unique)) for axis in range(3)],
                    axis=1)
    low = unique[chosen]
    return Rois(
        np.vstack([frontier, low]).astype(np.int64),
        np.vstack([frontier_normals, _unit(sums[chosen])]),
        np.concatenate([np.full(len(frontier), RoiKind.FRONTIER),
                        np.full(len(low), RoiKind.LOW_CONFIDENCE)]).astype(np.uint8),
    )
