"""Viewpoint scoring on a mapped wall: frontiers by ray marching, ROIs that face the camera, render sums."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from asr_common.geometry import Intrinsics, Pose, camera_pose
from asr_common.map_layout import RoiKind, VoxelState
from asr_mapping.rasterizer import Surfels, rasterize
from asr_mapping.rois import Rois
from asr_mapping.scoring import ExplorationTerm, ScoringConfig, score_viewpoints
from asr_mapping.surfel_map import training_camera
from asr_mapping.voxels import VoxelMap

K = Intrinsics(width=128, height=128, fx=100.0, fy=100.0, cx=63.5, cy=63.5)
START = np.array([0.15, 0.15, 1.05])
FORWARD = camera_pose(START, yaw=0.0)  # looks along +x at a wall 2.1 m away
BACKWARD = camera_pose(START, yaw=np.pi)


def mapped_wall() -> VoxelMap:
    grid = VoxelMap(resolution=0.3)
    grid.integrate(np.full((128, 128), 2.1, np.float32), K, FORWARD.rotation, FORWARD.position)
    return grid


def no_rois() -> Rois:
    return Rois(np.zeros((0, 3), np.int64), np.zeros((0, 3)), np.zeros(0, np.uint8))


def wall_surfels(confidence: float) -> Surfels:
    """A dense sheet of opaque surfels on the wall plane x = 2.25, facing -x."""
    ys, zs = np.meshgrid(np.arange(-2.0, 2.0, 0.02), np.arange(-1.0, 3.0, 0.02))
    n = ys.size
    means = torch.tensor(np.stack([np.full(n, 2.25), ys.ravel(), zs.ravel()], 1), dtype=torch.float32)
    facing = torch.tensor([[np.cos(np.pi / 4), 0.0, -np.sin(np.pi / 4), 0.0]],
                          dtype=torch.float32).expand(n, 4)  # +z to -x
    return Surfels(means, facing, torch.full((n, 2), 0.02), torch.full((n, 3), 0.5), torch.full((n,), 0.95),
                   torch.full((n,), confidence))


def brute_force_frontiers(grid: VoxelMap, pose: Pose, config: ScoringConfig) -> set[tuple[int, int, int]]:
    """Fine steps along each scoring ray, collecting frontier voxels until the first non-free one."""
    states = grid.states()
    frontier = {tuple(i) for i in grid.frontiers()}
    camera = training_camera(K, (config.width, config.height), pose.rotation, pose.position)
    found = set()
    for v in range(config.height):
        for u in range(config.width):
            direction = pose.rotation @ np.array([(u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy, 1.0])
            for t in np.arange(0.0, config.depth_max, grid.resolution / 20):
                index = tuple(grid.index_of((pose.position + t * direction)[None])[0])
                inside = all(0 <= i < s for i, s in zip(index, states.shape))
                if not inside or states[index] != VoxelState.FREE:
                    break
                if index in frontier:
                    found.add(index)
    return found


def test_visible_frontiers_are_those_the_rays_reach() -> None:
    grid = mapped_wall()
    config = ScoringConfig(width=16, height=16)
    side = camera_pose(START + np.array([0.9, 0.0, 0.0]), yaw=np.pi / 2)  # inside the free wedge, looking across it
    scores = score_viewpoints(grid, wall_surfels(0.0), no_rois(), [FORWARD, BACKWARD, side], intrinsics=K,
                              config=config)
    for k, pose in enumerate([FORWARD, BACKWARD, side]):
        truth = len(brute_force_frontiers(grid, pose, config))
        assert scores.visible_frontiers[k] == pytest.approx(truth, rel=0.05, abs=1)
    assert scores.visible_frontiers[2] > 0
    # Facing the known free wedge most rays end on the wall; facing back, in unknown space.
    assert scores.unexplored_share[0] < 0.2 and scores.unexplored_share[1] > 0.9


def test_a_roi_counts_when_a_ray_reaches_it_and_it_faces_the_camera() -> None:
    grid = mapped_wall()
    wall = grid.index_of(np.array([[2.25, 0.15, 1.05]]))[0]
    behind = wall + np.array([2, 0, 0])  # unknown space past the wall: no ray gets there
    rois = Rois(np.stack([wall, wall + np.array([0, 1, 0]), behind]),
                np.array([[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]]),
                np.full(3, RoiKind.LOW_CONFIDENCE, np.uint8))
    scores = score_viewpoints(grid, wall_surfels(0.0), rois, [FORWARD, BACKWARD], intrinsics=K)
    assert scores.roi_ids[0].tolist() == [0]  # 1 faces away, 2 is hidden behind the wall
    assert scores.roi_ids[1].tolist() == []


def test_render_sums_follow_the_rendered_maps() -> None:
    grid = mapped_wall()
    config = ScoringConfig(width=24, height=24)
    for confidence in (0.0, 0.6):
        surfels = wall_surfels(confidence)
        scores = score_viewpoints(grid, surfels, no_rois(), [FORWARD, BACKWARD], intrinsics=K, config=config)
        with torch.no_grad():
            render = rasterize(surfels, training_camera(K, (24, 24), FORWARD.rotation, FORWARD.position))
        assert scores.opacity_sum[0] == pytest.approx(float(render.opacity.sum()), rel=1e-5)
        assert scores.confidence_sum[0] == pytest.approx(float(render.confidence.sum()), rel=1e-5, abs=1e-6)
        assert scores.opacity_sum[0] > 0.9 * 24 * 24 and scores.opacity_sum[1] == 0
        # (1 - confidence) x depth / d_max over a wall 2.1 m away filling the view.
        assert scores.exploitation[0] == pytest.approx((1 - confidence) * 2.1 / 4.0, rel=0.02)
        assert scores.exploitation[1] == 0


def test_an_empty_map_sees_only_unknown_space() -> None:
    empty = Surfels(*(torch.zeros(0, k) for k in (3, 4, 2, 3)), torch.zeros(0), torch.zeros(0))
    scores = score_viewpoints(VoxelMap(), empty, no_rois(), [FORWARD], intrinsics=K)
    assert scores.visible_frontiers.tolist() == [0] and scores.unexplored_share.tolist() == [1.0]
    assert scores.opacity_sum.tolist() == [0.0] and scores.roi_ids[0].tolist() == []


def test_a_ray_stops_at_the_mapped_surface_even_where_its_voxel_counts_as_free() -> None:
    grid = mapped_wall()
    wall = grid.states() == VoxelState.OCCUPIED
    grid.log_odds[wall] = grid.model.minimum  # the wall's voxels count as free: more rays missed than hit them
    assert not (grid.states() == VoxelState.OCCUPIED).any()
    empty = Surfels(*(torch.zeros(0, k) for k in (3, 4, 2, 3)), torch.zeros(0), torch.zeros(0))
    config = ScoringConfig(width=16, height=16)
    without = score_viewpoints(grid, empty, no_rois(), [FORWARD], intrinsics=K, config=config)
    with_wall = score_viewpoints(grid, wall_surfels(0.5), no_rois(), [FORWARD], intrinsics=K, config=config)
    assert without.unexplored_share[0] > 0.5  # through the "free" wall into the unknown behind it
    assert with_wall.unexplored_share[0] < 0.2  # the surfel map's wall stops the rays


def test_the_volume_term_tells_a_small_pocket_from_open_unknown_space() -> None:
    grid = mapped_wall()
    centres = grid.centres(np.argwhere(np.ones(grid.shape, bool))).reshape(*grid.shape, 3)
    pocket = (np.abs(centres[..., 0] - 1.35) < 0.1) & (grid.states() == VoxelState.FREE)
    grid.observed[pocket] = False  # one unknown slab of voxels between the camera and the mapped wall
    rays, volume = (score_viewpoints(grid, wall_surfels(0.5), no_rois(), [FORWARD, BACKWARD], intrinsics=K,
                                     config=ScoringConfig(width=16, height=16, exploration=term))
                    for term in ExplorationTerm)
    # By ActiveGS's share of rays the pocket looks like open space ...
    assert rays.unexplored_share[0] > 0.8 and rays.unexplored_share[1] > 0.9
    # ... by the unknown length along the rays it is one voxel deep, the space behind the robot 4 m.
    assert volume.unexplored_share[0] < 0.15 and volume.unexplored_share[1] > 0.85
    assert np.all(volume.unexplored_share <= rays.unexplored_share)


def test_space_looked_through_without_a_return_is_not_unexplored_for_the_same_view_again() -> None:
    """A view onto open space beyond the range returns nothing; scored again it must not promise that space."""
    grid = VoxelMap(resolution=0.3)
    open_view = np.zeros((128, 128), np.float32)
    grid.integrate(np.full((128, 128), 2.1, np.float32), K, FORWARD.rotation, FORWARD.position)
    config = ScoringConfig(width=16, height=16)
    empty = Surfels(*(torch.zeros(0, k) for k in (3, 4, 2, 3)), torch.zeros(0), torch.zeros(0))
    before = score_viewpoints(grid, empty, no_rois(), [BACKWARD], intrinsics=K, config=config)
    grid.integrate(open_view, K, BACKWARD.rotation, BACKWARD.position, no_return_range=config.depth_max)
    after = score_viewpoints(grid, empty, no_rois(), [BACKWARD], intrinsics=K, config=config)
    assert before.unexplored_share[0] > 0.9
    assert after.unexplored_share[0] < 0.1
