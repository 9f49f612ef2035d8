"""ROIs: frontiers with normals towards free space, crowded low-confidence voxels touching free space."""

from __future__ import annotations

import numpy as np
import torch

from asr_common.geometry import Intrinsics
from asr_common.map_layout import RoiKind, VoxelState
from asr_mapping.clouds import map_clouds, unpack
from asr_mapping.rasterizer import Surfels
from asr_mapping.rois import regions_of_interest
from asr_mapping.voxels import VoxelMap

LOOK_X = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


def mapped_plane() -> VoxelMap:
    grid = VoxelMap(resolution=0.3)
    grid.integrate(np.full((128, 128), 2.1, np.float32),
                   Intrinsics(width=128, height=128, fx=100.0, fy=100.0, cx=63.5, cy=63.5), LOOK_X,
                   np.array([0.15, 0.15, 0.15]))
    return grid


def test_frontier_rois_point_into_free_space() -> None:
    grid = mapped_plane()
    none = np.zeros((0, 3))
    rois = regions_of_interest(grid, means=none, normals=none, opacities=np.zeros(0), confidences=np.zeros(0))
    assert len(rois.indices) == len(grid.frontiers()) and np.all(rois.kinds == RoiKind.FRONTIER)
    states = grid.states()
    for index, normal in zip(rois.indices, rois.normals):
        step = np.round(normal / np.abs(normal).max()).astype(int) if np.abs(normal).max() > 0 else np.zeros(3, int)
        neighbour = index + np.sign(step) * (np.abs(normal) == np.abs(normal).max())
        if np.all((neighbour >= 0) & (neighbour < np.array(states.shape))):
            assert states[tuple(neighbour)] == VoxelState.FREE


def test_crowded_low_confidence_voxels_touching_free_space_are_rois() -> None:
    grid = mapped_plane()
    wall_voxel = grid.index_of(np.array([[2.25, 0.15, 0.15]]))[0]
    centre = grid.centres(wall_voxel[None])[0]
    rng = np.random.default_rng(0)
    means = centre + rng.uniform(-0.1, 0.1, size=(8, 3))
    normals = np.tile([-1.0, 0.0, 0.0], (8, 1))
    rois = regions_of_interest(grid, means=means, normals=normals, opacities=np.full(8, 0.9),
                               confidences=np.full(8, 0.1))
    low = rois.indices[rois.kinds == RoiKind.LOW_CONFIDENCE]
    assert [tuple(x) for x in low] == [tuple(wall_voxel)]
    assert np.allclose(rois.normals[rois.kinds == RoiKind.LOW_CONFIDENCE], [[-1.0, 0.0, 0.0]])
    few = regions_of_interest(grid, means=means[:5], normals=normals[:5], opacities=np.full(5, 0.9),
                              confidences=np.full(5, 0.1))
    confident = regions_of_interest(grid, means=means, normals=normals, opacities=np.full(8, 0.9),
                                    confidences=np.full(8, 0.5))
    for rois in (few, confident):
        assert not np.any(rois.kinds == RoiKind.LOW_CONFIDENCE)


def test_map_clouds_carry_named_fields_and_counts() -> None:
    grid = mapped_plane()
    n = 3
    surfels = Surfels(torch.zeros(n, 3), torch.tensor([[1.0, 0, 0, 0]] * n), torch.full((n, 2), 0.02),
                      torch.full((n, 3), 0.5), torch.full((n,), 0.9), torch.full((n,), 0.2))
    maps = map_clouds(grid, surfels)
    assert maps.num_gaussians == 3 and maps.num_frontiers == len(grid.frontiers())
    gaussians = unpack(maps.clouds['gaussians'])
    assert list(gaussians) == ['x', 'y', 'z', 'opacity', 'confidence', 'r', 'g', 'b', 'scale_u', 'scale_v',
                              'qw', 'qx', 'qy', 'qz']
    assert np.allclose(gaussians['opacity'], 0.9)
    rois = unpack(maps.clouds['rois'])
    assert len(rois['id']) == maps.num_rois and np.array_equal(rois['id'], np.arange(maps.num_rois))
    assert len(unpack(maps.clouds['occupancy'])['x']) == maps.num_occupied
    assert len(unpack(maps.clouds['free_space'])['x']) == maps.num_free > 0


def test_a_low_confidence_roi_that_enough_frames_observed_is_retired() -> None:
    grid = mapped_plane()
    wall_voxel = grid.index_of(np.array([[2.25, 0.15, 0.15]]))[0]
    means = grid.centres(wall_voxel[None])[0] + np.random.default_rng(0).uniform(-0.1, 0.1, size=(8, 3))
    surfels = dict(means=means, normals=np.tile([-1.0, 0.0, 0.0], (8, 1)), opacities=np.full(8, 0.9),
                   confidences=np.full(8, 0.1))
    assert grid.views[tuple(wall_voxel)] == 1  # one frame observed it
    assert np.any(regions_of_interest(grid, **surfels, max_views=2).kinds == RoiKind.LOW_CONFIDENCE)
    assert not np.any(regions_of_interest(grid, **surfels, max_views=1).kinds == RoiKind.LOW_CONFIDENCE)
    frontier = regions_of_interest(grid, **surfels, max_views=1).kinds == RoiKind.FRONTIER
    assert frontier.sum() == len(grid.frontiers())  # frontiers are never retired
