"""Map quality against a scene's ground truth: test views in free space, completeness and accuracy.

Test views are sampled uniformly in the scene's free space (at least 0.5 m from any
obstacle) with uniformly random orientation, away from the trajectory. Completeness and accuracy compare surfel
centres with points sampled on the ground-truth surface (HGS-Planner's protocol) at
5 cm. LPIPS needs backbone weights that no package ships offline; ``Metrics.lpips`` stays None
unless the user gives them.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from asr_common.geometry import Pose


class Metrics(NamedTuple):
    """The paper's Table I columns for one map (path length and timing come from the episode)."""

    psnr: float
    ssim: float
    depth_mae: float
    completeness: float
    accuracy: float
    lpips: float | None = None


def sample_test_views(free_space, count: int, *, seed: int, trajectory: np.ndarray | None = None,
                      min_distance: float = 0.3, clearance: float = 0.5) -> list[Pose]:
    """``count`` camera poses uniform in free space, random rotations, ``min_distance`` from the trajectory.

    Views keep ``clearance`` from every obstacle: a camera pressed against a wall sees
    less than a depth sensor's minimum range, which says nothing about the map.
    """
    rng = np.random.default_rng(seed)
    distance = ndimage.distance_transform_edt(free_space.free) * free_space.resolution
    cells = np.argwhere(distance - free_space.resolution / 2 >= clearance)
    if not len(cells):
        raise ValueError(f'No free space with {clearance} m clearance to sample test views in.')
    centres = free_space.origin + (cells + 0.5) * free_space.resolution
    poses: list[Pose] = []
    tree = cKDTree(trajectory) if trajectory is not None and len(trajectory) else None
    for _ in range(1000):
        if len(poses) >= count:
            break
        picks = centres[rng.integers(0, len(centres), size=count)]
        positions = picks + rng.uniform(-0.5, 0.5, size=picks.shape) * free_space.resolution
        if tree is not None:
            positions = positions[tree.query(positions)[0] >= min_distance]
        rotations = Rotation.random(len(positions), random_state=rng).as_matrix()
        poses += [Pose(r, p) for r, p in zip(rotations, positions)]
    if len(poses) < count:
        raise ValueError(f'Only {len(poses)} of {count} test views lie {min_distance} m from the trajectory.')
    return poses[:count]


def completeness_accuracy(centres: np.ndarray, surface: np.ndarray, *, threshold: float = 0.05) -> tuple[float, float]:
    """Share of surface points with a centre within ``threshold``, and of centres within it of the surface."""
    if len(centres) == 0:
        return 0.0, 0.0
    completeness = float((cKDTree(centres).query(surface)[0] <= threshold).mean())
    accuracy = float((cKDTree(surface).query(centres)[0] <= threshold).mean())
    return completeness, accuracy
