"""A ground robot's space on a voxel map: floors, the camera layer, footing along moves, and its candidates."""

from __future__ import annotations

import numpy as np
import pytest

from asr_common.geometry import camera_pose, yaw_pitch
from asr_common.ground_reach import GroundReach
from asr_common.map_layout import VoxelState
from asr_skeleton.graph import line_is_free
from asr_skeleton.ground import floor_levels, ground_space
from asr_skeleton.topology import MapView, Profile, TopologyConfig, finish, prepare

RES = 0.3
REACH = GroundReach(camera_height=1.2, pitch_min=0.0, pitch_max=0.0, max_climb=0.35)
ROBOT = np.array([0.45, 0.45, 0.15 + 1.2])  # over column (1, 1), whose floor voxel 0 has its centre at 0.15


def room() -> np.ndarray:
    """A floor at z index 0; a stair of one- and two-voxel risers up to a platform (x 3..4 -> 5..7); a desk three
    voxels high (0.9 m: more than a step and the one voxel the floors' quantisation adds)."""
    states = np.full((10, 8, 12), VoxelState.FREE, np.uint8)
    states[:, :, 0] = VoxelState.OCCUPIED
    for x, top in ((3, 1), (4, 3), (5, 4), (6, 4), (7, 4)):
        states[x, :4, 1:top + 1] = VoxelState.OCCUPIED
    states[1:3, 5:7, 1:4] = VoxelState.OCCUPIED  # the desk
    return states


def test_each_voxel_has_the_floor_under_it() -> None:
    levels = floor_levels(room())
    assert levels[1, 1, 5] == 0 and levels[4, 1, 5] == 3 and levels[6, 1, 8] == 4 and levels[1, 5, 6] == 3
    assert levels[1, 1, 0] == -1  # nothing under the floor itself


def test_the_camera_layer_lies_camera_height_above_each_floor() -> None:
    ground = ground_space(room(), origin=np.zeros(3), resolution=RES, robot=ROBOT, reach=REACH, top=1.8)
    assert ground.layer[1, 1, 4] and not ground.layer[1, 1, 3] and not ground.layer[1, 1, 5]
    assert ground.layer[6, 1, 8]  # on the platform: four voxels up
    assert ground.floor_z[1, 1, 4] == pytest.approx(0.15)  # the robot's own floor, exactly
    assert not ground.space[1, 1, 8]  # 2.1 m above the floor: above the space it moves in


def test_a_level_floor_on_a_voxel_boundary_is_the_robots_own_on_either_side_of_it() -> None:
    """The floor's surface is the top face of voxel 0 (z 0.3 m); some columns saw its points in voxel 1 above."""
    states = room()
    states[5:, 5:, 1] = VoxelState.OCCUPIED  # the floor's points over the boundary
    states[8, 6, 1:3] = VoxelState.OCCUPIED  # a block two voxels high: a floor of its own
    robot = np.array([0.45, 0.45, 0.3 + 1.2])
    ground = ground_space(states, origin=np.zeros(3), resolution=RES, robot=robot, reach=REACH, top=1.8)
    assert ground.floor_z[1, 1, 6] == pytest.approx(0.3) and ground.floor_z[6, 6, 6] == pytest.approx(0.3)
    assert ground.layer[6, 6, 5]  # the camera at 1.5 m, as over the rest of the floor
    assert ground.floor_z[8, 6, 6] == pytest.approx(0.75)  # its voxel's centre
    # off a boundary (the floor inside voxel 0) a floor seen one voxel up is another floor
    ground = ground_space(states, origin=np.zeros(3), resolution=RES, robot=ROBOT, reach=REACH, top=1.8)
    assert ground.floor_z[6, 6, 6] == pytest.approx(0.45)


def test_no_camera_stands_at_the_edge_of_a_drop_but_a_stair_is_no_drop() -> None:
    """The platform (x 5..7, floor voxel 4) ends at x 7 above the floor (voxel 0): a drop of 1.2 m."""
    ground = ground_space(room(), origin=np.zeros(3), resolution=RES, robot=ROBOT, reach=REACH, top=1.8)
    assert ground.space[7, 1, 8] and not ground.layer[7, 1, 8]  # the robot may go there, no view stands there
    assert ground.layer[6, 1, 8] and ground.layer[4, 1, 7] and ground.layer[3, 1, 5]  # the treads: 0.3 and 0.6 m


def test_a_move_keeps_its_footing_up_a_stair_but_not_onto_a_desk() -> None:
    states = room()
    ground = ground_space(states, origin=np.zeros(3), resolution=RES, robot=ROBOT, reach=REACH, top=1.8)
    up_the_stair = (np.array([1.0, 1.0, 4.0]), np.array([7.0, 1.0, 8.0]))
    onto_the_desk = (np.array([1.0, 1.0, 4.0]), np.array([1.0, 6.0, 7.0]))
    assert line_is_free(ground.space, *up_the_stair, floors=ground.floors)
    free = states == VoxelState.FREE
    assert line_is_free(free, *onto_the_desk)  # free voxels all the way: only the footing forbids it
    assert not line_is_free(free, *onto_the_desk, floors=ground.floors)
    assert not ground.space[1, 6, 7] and ground.space[6, 1, 8]  # the desk's top is no floor walked to, the platform is


def test_the_floor_the_robot_stands_on_goes_on_where_unseen_but_a_seen_hole_is_none() -> None:
    states = room()
    states[1, 3, 0] = VoxelState.UNKNOWN  # not looked at yet
    states[8, 6, 0] = VoxelState.FREE  # a hole a ray went through
    ground = ground_space(states, origin=np.zeros(3), resolution=RES, robot=ROBOT, reach=REACH, top=1.8)
    assert ground.layer[1, 3, 4] and not ground.space[8, 6, 4]


def test_ground_candidates_stand_at_camera_height_and_pitch_as_the_mount_does(mapped) -> None:
    scene, view, scorer = mapped
    floor = scene.rooms[0].low[2]
    config = TopologyConfig(profile=Profile.GROUND, reach=REACH)
    config = config._replace(candidates=config.candidates._replace(pitch_range=(0.0, 0.0)))
    robot = camera_pose(np.array([*scene.start_pose.position[:2], floor + REACH.camera_height]), yaw=0.0)
    prepared = prepare(view, robot, config=config, rng=np.random.default_rng(0))
    assert prepared.candidates and prepared.floors is not None
    heights = np.array([c.position[2] for c in prepared.candidates]) - floor
    assert heights == pytest.approx(np.full(len(heights), REACH.camera_height))
    assert [yaw_pitch(c)[1] for c in prepared.candidates] == pytest.approx(np.zeros(len(heights)), abs=1e-9)
    topology = finish(prepared, view, *scorer(prepared.candidates), trajectory=robot.position[None], config=config)
    assert len(topology.candidate_nodes) and 'not connected' not in topology.status


def test_a_map_without_any_floor_seen_below_the_robots_level_offers_no_ground_candidates() -> None:
    states = np.full((6, 6, 10), VoxelState.FREE, np.uint8)  # free space, no floor anywhere, not even unknown
    view = MapView(states, np.zeros(states.shape, bool), np.zeros(3), RES, np.zeros((0, 3)), np.zeros((0, 3)))
    config = TopologyConfig(profile=Profile.GROUND, reach=REACH)
    prepared = prepare(view, camera_pose(np.array([0.9, 0.9, 1.35]), yaw=0.0), config=config,
                       rng=np.random.default_rng(0))
    assert not prepared.candidates and 'no skeleton' in ' '.join(prepared.problems)


def test_the_robots_floor_below_the_maps_grid_still_holds_it_up() -> None:
    """A first frame that saw no floor gives a grid that starts above it (the clouds span what was seen)."""
    states = room()[:, :, 2:]
    states[states == VoxelState.OCCUPIED] = VoxelState.UNKNOWN  # nothing seen below the camera yet
    ground = ground_space(states, origin=np.array([0.0, 0.0, 2 * RES]), resolution=RES, robot=ROBOT, reach=REACH,
                          top=1.8)
    assert ground.layer[1, 1, 2] and ground.floor_z[1, 1, 2] == pytest.approx(0.15)  # z index 4 of the full grid


def test_a_move_alongside_a_stair_keeps_its_base_clear_of_the_treads() -> None:
    ground = ground_space(room(), origin=np.zeros(3), resolution=RES, robot=ROBOT, reach=REACH, top=1.8)
    beside = (np.array([1.0, 3.7, 4.0]), np.array([9.0, 3.7, 4.0]))  # the camera's voxels are over the floor
    farther = (np.array([3.0, 4.4, 4.0]), np.array([9.0, 4.4, 4.0]))  # (past the desk, whose side it would meet)
    assert line_is_free(ground.space, *beside)
    assert ground.floors.keeps_footing(np.round(np.linspace(*beside, 20)).astype(int))  # the floor is level
    assert not line_is_free(ground.space, *beside, floors=ground.floors)  # a tread meets the base's side
    assert line_is_free(ground.space, *farther, floors=ground.floors)
