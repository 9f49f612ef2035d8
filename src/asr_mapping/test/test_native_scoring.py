"""Viewpoint scoring in native code against the NumPy and PyTorch reference, on random maps."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from asr_common.geometry import Intrinsics, Pose
from asr_mapping import scoring
from asr_mapping.rasterizer import Backend, Surfels
from asr_mapping.rois import Rois
from asr_mapping.voxels import VoxelMap

K = Intrinsics(width=128, height=96, fx=90.0, fy=90.0, cx=63.5, cy=47.5)


def random_map(seed: int) -> tuple[VoxelMap, Rois]:
    """A 20 x 16 x 8 grid of random unknown, free and occupied voxels (mostly free), and random ROIs.

    Half the unknown voxels were looked through by rays with no return.
    """
    rng = np.random.default_rng(seed)
    voxels = VoxelMap(resolution=0.3)
    voxels.origin = np.array([-0.45, -0.3, -0.15])
    voxels.observed = rng.random((20, 16, 8)) < 0.8
    voxels.log_odds = np.where(rng.random((20, 16, 8)) < 0.15, 3.0, -2.0).astype(np.float32)
    voxels.views = np.zeros((20, 16, 8), np.uint16)
    voxels.looked_through = ~voxels.observed & (rng.random((20, 16, 8)) < 0.5)
    indices = np.unique(rng.integers(0, (20, 16, 8), (60, 3)), axis=0)
    normals = rng.normal(size=(len(indices), 3))
    rois = Rois(indices, normals / np.linalg.norm(normals, axis=1, keepdims=True), np.zeros(len(indices), np.uint8))
    return voxels, rois


def random_poses(count: int, seed: int) -> list[Pose]:
    rng = np.random.default_rng(seed)
    rotations = Rotation.random(count, random_state=seed).as_matrix()
    return [Pose(r, p) for r, p in zip(rotations, rng.uniform([0.5, 0.5, 0.5], [5.0, 4.0, 2.0], (count, 3)))]


def random_surface(count: int, rays: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.where(rng.random((count, rays)) < 0.5, np.inf, rng.uniform(0.1, 4.0, (count, rays))).astype(np.float32)


@pytest.mark.parametrize('term', list(scoring.ExplorationTerm))
@pytest.mark.parametrize('seed', [0, 1, 2])
def test_the_native_rays_match_the_reference_sample_for_sample(seed: int, term: scoring.ExplorationTerm) -> None:
    voxels, rois = random_map(seed)
    poses = random_poses(12, seed)
    config = scoring.ScoringConfig(width=20, height=15, exploration=term)
    grid = scoring._grid(voxels, rois)
    camera = scoring.training_camera(K, (config.width, config.height), np.eye(3), np.zeros(3))
    directions = scoring._ray_directions(camera)
    surface = random_surface(len(poses), len(directions), seed)
    reference = scoring._march_reference(voxels, grid, rois, poses, directions, surface, config)
    ours = scoring._march_native(voxels, grid, poses, directions, surface, config)
    assert reference.frontiers.sum() > 0 and reference.unexplored.max() > 0 and len(reference.roi_ids) > 0
    np.testing.assert_array_equal(ours.frontiers, reference.frontiers)
    np.testing.assert_allclose(ours.unexplored, reference.unexplored, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(ours.cameras, reference.cameras)
    np.testing.assert_array_equal(ours.roi_ids, reference.roi_ids)


def test_native_scoring_matches_the_reference_scoring() -> None:
    voxels, rois = random_map(3)
    poses = random_poses(30, 3)
    g = torch.Generator().manual_seed(3)
    n = 5000
    means = torch.rand(n, 3, generator=g) * torch.tensor([5.4, 4.2, 2.1]) - torch.tensor([0.45, 0.3, 0.15])
    surfels = Surfels(means, torch.randn(n, 4, generator=g), torch.rand(n, 2, generator=g) * 0.06 + 0.01,
                      torch.rand(n, 3, generator=g), torch.rand(n, generator=g) * 0.9 + 0.1, torch.rand(n, generator=g))
    scores = {backend: scoring.score_viewpoints(voxels, surfels, rois, poses, intrinsics=K,
                                                config=scoring.ScoringConfig(batch=7, backend=backend))
              for backend in (Backend.REFERENCE, Backend.NATIVE)}
    reference, ours = scores[Backend.REFERENCE], scores[Backend.NATIVE]
    assert reference.opacity_sum.max() > 10  # the candidates see surfels
    np.testing.assert_array_equal(ours.visible_frontiers, reference.visible_frontiers)
    np.testing.assert_array_equal(ours.unexplored_share, reference.unexplored_share)
    for field in ('confidence_sum', 'opacity_sum', 'exploitation'):
        np.testing.assert_allclose(getattr(ours, field), getattr(reference, field), rtol=1e-4, atol=1e-3)
    for mine, theirs in zip(ours.roi_ids, reference.roi_ids):
        np.testing.assert_array_equal(mine, theirs)
