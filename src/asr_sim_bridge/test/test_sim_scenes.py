"""Built-in scenes: deterministic by seed, every room reachable through free space, textured."""

from __future__ import annotations

import numpy as np
import open3d as o3d
import pytest
from scipy import ndimage
from scipy.spatial import cKDTree

from asr_common.errors import SceneError
from asr_sim_bridge.sim.builtin_scenes import (
    BUILTIN_SCENES,
    SeedFamily,
    builtin_scene,
    family_of,
    seed_for,
)
from asr_sim_bridge.sim.camera import RgbdCamera, sim_camera


@pytest.mark.parametrize('name', BUILTIN_SCENES)
def test_same_seed_same_scene_other_seed_other_scene(name: str) -> None:
    a, b, c = builtin_scene(name, 5), builtin_scene(name, 5), builtin_scene(name, 6)
    assert np.array_equal(np.asarray(a.mesh.vertices), np.asarray(b.mesh.vertices))
    assert np.array_equal(a.free_space.free, b.free_space.free)
    assert np.array_equal(a.colour.tiles, b.colour.tiles)
    assert not np.array_equal(np.asarray(a.mesh.vertices).shape, np.asarray(c.mesh.vertices).shape) or \
        not np.allclose(np.asarray(a.mesh.vertices), np.asarray(c.mesh.vertices))


@pytest.mark.parametrize(('name', 'seed'), [(n, s) for n in BUILTIN_SCENES for s in (0, 1, 1_000_000)])
def test_every_room_is_reachable_through_free_space(name: str, seed: int) -> None:
    scene = builtin_scene(name, seed)
    labels, _ = ndimage.label(scene.free_space.free)  # 6-connectivity: no squeezing through corners
    start = labels[tuple(scene.free_space.index(scene.start_pose.position[None])[0])]
    assert start > 0
    for room in scene.rooms:
        centre = np.array([*room.centre[:2], room.low[2] + 1.2])
        assert labels[tuple(scene.free_space.index(centre[None])[0])] == start, f'room at {room.centre} unreachable'
    if name == 'two_storey':
        heights = scene.free_space.centres()[labels[scene.free_space.free] == start][:, 2]
        assert heights.min() < 1.0 and heights.max() > 4.0  # the stairwell joins both floors


def test_free_space_is_exact_at_walls_and_furniture() -> None:
    scene = builtin_scene('apartment', 2)
    checker_points = scene.free_space.centres()
    raycaster = scene.raycasting_scene()
    distance = raycaster.compute_distance(o3d.core.Tensor(checker_points.astype(np.float32))).numpy()
    assert distance.min() >= scene.free_space.resolution / 2 - 1e-3  # no free voxel touches a surface


def test_seed_families_are_disjoint() -> None:
    for family in SeedFamily:
        assert family_of(seed_for(family, 7)) is family and family_of(seed_for(family, 999_999)) is family
    assert seed_for(SeedFamily.TEST, 0) > seed_for(SeedFamily.VALIDATION, 999_999) > seed_for(SeedFamily.TRAIN, 999_999)
    with pytest.raises(ValueError, match='scene index'):
        seed_for(SeedFamily.TRAIN, 1_000_000)  # it would be a validation scene


def test_surfaces_carry_high_frequency_texture() -> None:
    scene = builtin_scene('two_room', 0)
    frame = RgbdCamera(scene, sim_camera(width=128, height=128)).render(scene.start_pose)
    gradient = np.abs(np.diff(frame.rgb.astype(float), axis=1)).mean()
    assert gradient > 8.0  # neighbouring pixels differ by several grey levels on average


def test_unknown_scene_is_a_clear_error() -> None:
    with pytest.raises(SceneError, match="Unknown built-in scene 'castle'"):
        builtin_scene('castle', 0)


def test_observable_surface_leaves_out_what_free_space_cannot_see() -> None:
    scene = builtin_scene('two_room', 0)
    everything = scene.surface_points(20_000)
    observable = scene.observable_surface_points(20_000)
    assert len(observable) == 20_000
    low = np.min([r.low for r in scene.rooms], axis=0) - 1e-3  # corners: the sample may lie on the edge
    high = np.max([r.high for r in scene.rooms], axis=0) + 1e-3
    inside = np.all((everything >= low) & (everything <= high), axis=1)
    assert inside.mean() < 0.8  # the outer faces of the shell are a good part of the mesh
    assert np.all((observable >= low) & (observable <= high))  # and none of them is observable
    assert (observable[:, 2] < 0.01).mean() > 0.05  # the floor is, seen from above


@pytest.mark.parametrize('name', ['two_room', 'apartment'])
def test_the_border_voxels_hold_the_nearest_free_voxel_of_every_point_near_the_surface(name: str) -> None:
    """observable_surface_points looks up only the free voxels near a blocked one (the open air of a site is
    most of its grid): for points up to the reach off the surface, or in solids, the answer is the same."""
    scene = builtin_scene(name, 0)
    free, reach = scene.free_space, 0.3
    o3d.utility.random.seed(3)
    cloud = scene.mesh.sample_points_uniformly(number_of_points=20_000, use_triangle_normal=True)
    points, normals = np.asarray(cloud.points), np.asarray(cloud.normals)
    queries = np.concatenate([points + reach * normals, points - reach * normals, points])
    border, every = free.border_centres(within=reach), free.centres()
    assert len(border) < len(every)
    nearest_border = cKDTree(border).query(queries)[0]
    nearest = cKDTree(every).query(queries)[0]
    np.testing.assert_allclose(nearest_border, nearest, atol=1e-9)
