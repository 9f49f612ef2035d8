"""Voxel integration: a known plane, growing bounds, frontiers, and a real rendered frame."""

from __future__ import annotations

import numpy as np
import pytest

from asr_common.geometry import Intrinsics
from asr_common.map_layout import VoxelState
from asr_mapping.voxels import LogOdds, VoxelMap
from asr_sim_bridge.sim.builtin_scenes import builtin_scene
from asr_sim_bridge.sim.camera import RgbdCamera, sim_camera

# Camera looking along world +x (optical z), y down = world -z, x right = world -y.
LOOK_X = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
K = Intrinsics(width=128, height=128, fx=100.0, fy=100.0, cx=63.5, cy=63.5)


def plane_depth(distance: float, size: int = 128) -> np.ndarray:
    return np.full((size, size), distance, dtype=np.float32)


def test_plane_marks_the_right_voxels_free_and_occupied() -> None:
    grid = VoxelMap(resolution=0.3)
    position = np.array([0.15, 0.15, 0.15])  # a voxel centre
    grid.integrate(plane_depth(2.1), K, LOOK_X, position)
    states = grid.states()
    centre_line = grid.index_of(np.array([[x, 0.15, 0.15] for x in np.arange(0.15, 3.0, 0.3)]))
    along = [VoxelState(states[tuple(i)]) for i in centre_line]
    # The plane at x = 2.25 lies in the voxel spanning [2.1, 2.4); everything before it is free.
    assert along[:7] == [VoxelState.FREE] * 7
    assert along[7] is VoxelState.OCCUPIED
    assert all(s is VoxelState.UNKNOWN for s in along[8:])
    occupied = grid.centres(np.argwhere(states == VoxelState.OCCUPIED))
    assert np.allclose(occupied[:, 0], 2.25)  # a single wall of voxels
    assert len(occupied) > 20


def test_repeated_views_saturate_at_the_clamps() -> None:
    model = LogOdds()
    grid = VoxelMap(resolution=0.3, log_odds=model)
    for _ in range(10):
        grid.integrate(plane_depth(2.1), K, LOOK_X, np.array([0.15, 0.15, 0.15]))
    assert grid.log_odds.max() == pytest.approx(model.maximum)
    assert grid.log_odds.min() == pytest.approx(model.minimum)


def test_bounds_grow_with_what_is_seen_and_keep_the_map() -> None:
    grid = VoxelMap(resolution=0.3)
    grid.integrate(plane_depth(1.0), K, LOOK_X, np.array([0.15, 0.15, 0.15]))
    before_shape, before_occupied = grid.shape, grid.centres(np.argwhere(grid.states() == VoxelState.OCCUPIED))
    stats = grid.integrate(plane_depth(1.0), K, LOOK_X, np.array([10.15, 0.15, 0.15]))
    assert stats.grew and grid.shape[0] > before_shape[0]
    after = grid.centres(np.argwhere(grid.states() == VoxelState.OCCUPIED))
    assert {tuple(np.round(p, 6)) for p in before_occupied} <= {tuple(np.round(p, 6)) for p in after}


def test_frontiers_are_free_voxels_next_to_unknown_ones() -> None:
    grid = VoxelMap(resolution=0.3)
    grid.integrate(plane_depth(2.1), K, LOOK_X, np.array([0.15, 0.15, 0.15]))
    states = grid.states()
    frontiers = grid.frontiers()
    assert len(frontiers) > 0
    assert np.all(states[tuple(frontiers.T)] == VoxelState.FREE)
    # The free voxel in front of the camera, deep inside the viewing frustum, is not a frontier.
    inner = tuple(grid.index_of(np.array([[1.35, 0.15, 0.15]]))[0])
    assert states[inner] == VoxelState.FREE
    assert inner not in {tuple(f) for f in frontiers}


def test_rendered_frame_of_a_built_in_scene_agrees_with_its_free_space() -> None:
    scene = builtin_scene('apartment', 0)
    model = sim_camera()
    frame = RgbdCamera(scene, model).render(scene.start_pose)
    k = model.intrinsics
    grid = VoxelMap(resolution=0.3)
    grid.integrate(frame.depth, k, scene.start_pose.rotation, scene.start_pose.position)
    states = grid.states()
    free_centres = grid.centres(np.argwhere(states == VoxelState.FREE))
    # Voxels the map calls free lie in the scene's free space (their centres, give or take a voxel at surfaces).
    inside = scene.free_space.contains(free_centres)
    assert inside.mean() > 0.9


def test_a_small_image_carves_free_space_as_a_large_one_does() -> None:
    """The ray strides follow the focal length: 64 pixels must not leave free space full of unknown holes."""
    free = []
    for size in (512, 64):
        k = Intrinsics(width=size, height=size, fx=size / (2 * np.tan(np.radians(30))),
                       fy=size / (2 * np.tan(np.radians(30))), cx=(size - 1) / 2, cy=(size - 1) / 2)
        grid = VoxelMap(resolution=0.3)
        grid.integrate(np.full((size, size), 3.9, np.float32), k, LOOK_X, np.zeros(3))
        free.append(int((grid.states() == VoxelState.FREE).sum()))
        assert grid.views.max() == 1 and (grid.views > 0).sum() == grid.observed.sum()
    assert free[1] >= 0.9 * free[0]


def half_open_depth(distance: float, size: int = 128) -> np.ndarray:
    """A wall ``distance`` away in the image's left half; no return in its right half (open beyond the range)."""
    depth = plane_depth(distance, size)
    depth[:, size // 2:] = 0.0
    return depth


def test_pixels_with_no_return_mark_the_unknown_voxels_they_look_through_up_to_the_range() -> None:
    grid = VoxelMap(resolution=0.3)
    position = np.array([0.15, 0.15, 0.15])
    grid.integrate(half_open_depth(2.1), K, LOOK_X, position, no_return_range=4.0)
    states = grid.states()
    # The right half of the image looks along -y (optical x right = world -y).
    open_side = [tuple(grid.index_of(np.array([[x, -0.6 * x, 0.15]]))[0]) for x in (1.0, 2.5, 3.3)]
    assert all(states[i] == VoxelState.UNKNOWN and grid.looked_through[i] for i in open_side)
    beyond = tuple(grid.index_of(np.array([[4.5, -2.7, 0.15]]))[0])  # past the sensor's range
    assert all(0 <= a < s for a, s in zip(beyond, grid.shape)) and not grid.looked_through[beyond]
    behind_wall = tuple(grid.index_of(np.array([[3.0, 0.6, 0.15]]))[0])  # the left half stopped at the wall
    assert not grid.looked_through[behind_wall]
    assert not grid.looked_through[states != VoxelState.UNKNOWN].any()


def test_a_no_return_ray_stops_at_a_mapped_surface_and_without_a_range_marks_nothing() -> None:
    grid = VoxelMap(resolution=0.3)
    position = np.array([0.15, 0.15, 0.15])
    grid.integrate(plane_depth(2.1), K, LOOK_X, position)  # the wall, mapped
    grid.integrate(np.zeros((128, 128), np.float32), K, LOOK_X, position)  # dropped out: no range given
    assert not grid.looked_through.any()
    grid.integrate(np.zeros((128, 128), np.float32), K, LOOK_X, position, no_return_range=4.0)
    behind_wall = tuple(grid.index_of(np.array([[3.0, 0.15, 0.15]]))[0])
    assert grid.states()[behind_wall] == VoxelState.UNKNOWN and not grid.looked_through[behind_wall]
