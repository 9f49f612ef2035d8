"""Camera geometry against the mesh, depth encodings, and robot motion against obstacles."""

from __future__ import annotations

import numpy as np
import open3d as o3d
import pytest

from asr_common.geometry import camera_pose, yaw_pitch
from asr_sim_bridge.sim.builtin_scenes import builtin_scene
from asr_sim_bridge.sim.camera import RgbdCamera, azure_kinect_720p, sim_camera
from asr_sim_bridge.sim.episode import SimRobot
from asr_sim_bridge.sim.kinect import (
    back_project,
    depth_image,
    depth_metres,
    organised_cloud,
)
from asr_sim_bridge.sim.robot import (
    REAL_MOTION,
    SIM_MOTION,
    CollisionChecker,
    Mode,
    step_durations,
    step_positions,
)
from asr_sim_bridge.sim.tour import scripted_tour

SCENE = builtin_scene('apartment', 4)


def world_points(depth: np.ndarray, model, pose) -> np.ndarray:
    points = back_project(depth, model.intrinsics).reshape(-1, 3)
    points = points[np.isfinite(points[:, 2])]
    return points @ pose.rotation.T + pose.position


@pytest.mark.parametrize('model', [sim_camera(), azure_kinect_720p()], ids=['sim', 'azure_kinect'])
def test_depth_back_projected_through_camera_info_lands_on_the_mesh(model) -> None:
    pose = camera_pose(SCENE.start_pose.position, yaw=0.7, pitch=0.3)
    frame = RgbdCamera(SCENE, model).render(pose)
    assert frame.depth.shape == (model.intrinsics.height, model.intrinsics.width)
    valid = frame.depth > 0
    assert valid.mean() > 0.5
    assert frame.depth[valid].min() >= model.depth_min and frame.depth[valid].max() <= model.depth_max
    points = world_points(frame.depth, model, pose)
    distance = SCENE.raycasting_scene().compute_distance(o3d.core.Tensor(points.astype(np.float32))).numpy()
    assert np.abs(distance).max() < 1e-3


def test_16uc1_and_32fc1_agree() -> None:
    frame = RgbdCamera(SCENE, sim_camera()).render(SCENE.start_pose)
    mm = depth_image(frame.depth, '16UC1')
    metres = depth_image(frame.depth, '32FC1')
    assert mm.dtype == np.uint16 and metres.dtype == np.float32
    assert np.array_equal(mm == 0, np.isnan(metres))
    assert np.abs(depth_metres(mm, '16UC1') - depth_metres(metres, '32FC1')).max() <= 0.0005 + 1e-6


def test_points2_layout_matches_the_driver() -> None:
    frame = RgbdCamera(SCENE, sim_camera(width=64, height=48)).render(SCENE.start_pose)
    cloud = organised_cloud(frame.depth, frame.rgb, sim_camera(width=64, height=48).intrinsics)
    assert cloud.shape == (48, 64) and cloud.dtype.itemsize == 32
    raw = np.frombuffer(cloud.tobytes(), dtype=np.uint8).reshape(48, 64, 32)
    z = raw[..., 8:12].copy().view('<f4')[..., 0]
    rgb = raw[..., 16:20].copy().view('<u4')[..., 0]
    assert np.allclose(z, np.where(frame.depth > 0, frame.depth, np.nan), equal_nan=True)
    assert np.array_equal((rgb >> 16) & 0xFF, frame.rgb[..., 0])


def free_point_near(scene, target: np.ndarray) -> np.ndarray:
    centres = scene.free_space.centres()
    checker = CollisionChecker(scene)
    order = np.argsort(np.linalg.norm(centres - target, axis=1))
    return next(centres[i] for i in order[:400] if checker.free(centres[i])[0])


def test_blocked_path_stops_before_the_obstacle() -> None:
    scene = builtin_scene('two_room', 0)
    robot = SimRobot(CollisionChecker(scene), profile=SIM_MOTION, mode=Mode.FREE_FLYING)
    wall_x = (scene.rooms[0].high[0] + scene.rooms[1].low[0]) / 2
    door = scene.doors[0]
    # A goal in the other room, straight through the wall beside the door.
    y = door.low[1] - 0.8 if door.low[1] - 0.8 > scene.rooms[0].low[1] + 0.3 else door.high[1] + 0.8
    start = free_point_near(scene, np.array([wall_x + 1.0, y, 1.2]))
    goal = free_point_near(scene, np.array([wall_x - 1.0, y, 1.2]))
    robot.reset(camera_pose(start, yaw=np.pi))
    outcome = robot.follow([camera_pose(goal, yaw=np.pi)])
    assert not outcome.reached and 'blocked' in outcome.reason
    assert outcome.steps, 'the robot should move up to the wall'
    assert robot.pose.position[0] > wall_x + CollisionChecker(scene).radius - 1e-6
    assert robot.frames_used == 1 + len(outcome.steps)
    assert robot.path_length == pytest.approx(sum(s.distance for s in outcome.steps))


def test_steps_are_03_m_and_end_on_the_goal() -> None:
    positions = step_positions(np.zeros(3), [np.array([1.0, 0, 0]), np.array([1.0, 1.0, 0])], step=0.3)
    gaps = np.linalg.norm(np.diff([np.zeros(3), *positions], axis=0), axis=1)
    assert np.allclose(gaps[:-1], 0.3, atol=1e-9) or np.all(gaps <= 0.3 + 1e-9)
    assert np.allclose(positions[-1], [1.0, 1.0, 0.0])
    assert len(positions) == 7


def test_real_robot_profile_takes_acceleration_into_account() -> None:
    # 3 m: 2.5 s up to 0.5 m/s over 0.625 m, 3.5 s at speed, 2.5 s down.
    assert sum(step_durations([0.3] * 10, REAL_MOTION)) == pytest.approx(8.5, rel=1e-6)
    # 1 m never reaches 0.5 m/s: accelerate over half, brake over the other half.
    assert sum(step_durations([0.25] * 4, REAL_MOTION)) == pytest.approx(2 * np.sqrt(2 * 0.5 / 0.2), rel=1e-6)
    assert sum(step_durations([0.3] * 10, SIM_MOTION)) == pytest.approx(3.0)


def test_budget_stops_the_robot() -> None:
    scene = builtin_scene('two_room', 0)
    robot = SimRobot(CollisionChecker(scene), profile=SIM_MOTION, mode=Mode.FREE_FLYING, frame_budget=4)
    goal = free_point_near(scene, scene.rooms[0].centre + [0, 0, 1.2 - scene.rooms[0].centre[2]])
    outcome = robot.follow([camera_pose(goal, yaw=0.0)])
    assert not outcome.reached and 'budget' in outcome.reason
    assert robot.frames_used == 4 and len(outcome.steps) == 3


@pytest.mark.parametrize('bad', [np.array([np.nan, 1.0, 1.0]), np.array([100.0, 0.0, 1.0])])
def test_nan_and_out_of_scene_goals_are_refused(bad: np.ndarray) -> None:
    robot = SimRobot(CollisionChecker(SCENE), profile=SIM_MOTION, mode=Mode.FREE_FLYING)
    assert robot.check_goal(camera_pose(bad, yaw=0.0))
    assert not robot.follow([camera_pose(bad, yaw=0.0)]).steps


def test_each_waypoint_of_a_path_sets_the_heading_of_its_segment() -> None:
    scene = builtin_scene('two_room', 0)
    robot = SimRobot(CollisionChecker(scene), profile=SIM_MOTION, mode=Mode.FREE_FLYING)
    start = scene.start_pose.position
    robot.reset(camera_pose(start, yaw=0.0))
    east, north = start + np.array([0.6, 0.0, 0.0]), start + np.array([0.6, 0.6, 0.0])
    steps = robot.follow([camera_pose(east, yaw=0.0), camera_pose(north, yaw=np.pi / 2)]).steps
    yaws = [yaw_pitch(s.pose)[0] for s in steps]
    assert len(steps) == 4
    assert yaws[:2] == pytest.approx([0.0, 0.0], abs=1e-9)  # the first segment keeps the first waypoint's heading
    assert yaws[2:] == pytest.approx([np.pi / 4, np.pi / 2], abs=1e-9)  # the second turns toward the second's


def test_a_short_step_that_turns_far_takes_the_turns_time() -> None:
    scene = builtin_scene('two_room', 0)
    robot = SimRobot(CollisionChecker(scene), profile=SIM_MOTION, mode=Mode.FREE_FLYING)
    start = scene.start_pose.position
    robot.reset(camera_pose(start, yaw=0.0))
    steps = robot.follow([camera_pose(start + np.array([0.05, 0.0, 0.0]), yaw=np.pi / 2)]).steps
    assert len(steps) == 1 and steps[0].distance == pytest.approx(0.05)
    assert steps[0].duration == pytest.approx((np.pi / 2) / SIM_MOTION.turn_rate)  # not 0.05 m at speed


def test_the_scripted_tour_looks_around_every_room() -> None:
    scene = builtin_scene('apartment', 0)
    tour = scripted_tour(scene)
    for room in scene.rooms:
        inside = [p for p in tour if np.all(p.position[:2] > room.low[:2]) and np.all(p.position[:2] < room.high[:2])]
        yaws = np.array([yaw_pitch(p)[0] for p in inside])
        headings = np.stack([np.cos(yaws), np.sin(yaws)], 1)
        for direction in ([1, 0], [0, 1], [-1, 0], [0, -1]):  # every way out of the room is looked at
            assert (headings @ np.array(direction) > np.cos(np.radians(45))).any()
        pitches = {round(yaw_pitch(p)[1], 2) for p in inside}
        assert max(pitches) > 0.3 and min(pitches) < -0.3  # both down at the floor and up at the ceiling
    outcome = SimRobot(CollisionChecker(scene), profile=SIM_MOTION, mode=Mode.FREE_FLYING,
                       frame_budget=1000).follow(tour)
    assert outcome.reached, outcome.reason


def test_a_step_that_passes_a_waypoint_goes_through_it() -> None:
    scene = builtin_scene('two_room', 0)
    robot = SimRobot(CollisionChecker(scene), profile=SIM_MOTION, mode=Mode.FREE_FLYING)
    start = robot.pose.position
    corner, end = start + [0.2, 0.0, 0.0], start + [0.2, 0.2, 0.0]
    plan = robot.plan([camera_pose(corner, yaw=0.0), camera_pose(end, yaw=0.0)])
    assert [len(c) for c in plan.corners] == [1, 0] and np.allclose(plan.corners[0][0], corner)
    assert plan.distances == pytest.approx([0.3, 0.1])  # along the path, not the 0.22 m chord
    outcome = robot.follow([camera_pose(corner, yaw=0.0), camera_pose(end, yaw=0.0)])
    assert outcome.reached and robot.path_length == pytest.approx(0.4)


def test_a_turn_on_the_spot_takes_a_frame_per_turn_step_only_when_asked_to() -> None:
    start = SCENE.start_pose
    yaw, _ = yaw_pitch(start)
    turned = camera_pose(start.position, yaw=yaw + 2.0)
    paper = SimRobot(CollisionChecker(SCENE), profile=SIM_MOTION, mode=Mode.FREE_FLYING)
    assert not paper.follow([turned]).steps and paper.frames_used == 1  # no frame on the spot
    turning = SimRobot(CollisionChecker(SCENE), profile=SIM_MOTION, mode=Mode.FREE_FLYING, turn_step=0.5)
    outcome = turning.follow([turned])
    assert outcome.reached and len(outcome.steps) == 4 and turning.frames_used == 5 and turning.path_length == 0.0
    assert all(np.allclose(s.pose.position, start.position) for s in outcome.steps)
    headings = [yaw_pitch(s.pose)[0] for s in outcome.steps]
    assert np.allclose(np.diff([yaw, *headings]), 0.5) and turning.sim_time == pytest.approx(2.0 / (np.pi / 2))


def plain_render(camera: RgbdCamera, pose) -> tuple[np.ndarray, np.ndarray]:
    """The camera's frame worked out on whole images at once, as the simplest pipeline would."""
    model, scene = camera.model, camera.scene
    directions = camera._rays @ pose.rotation.T.astype(np.float32)
    rays = np.hstack([np.broadcast_to(pose.position.astype(np.float32), directions.shape), directions])
    hits = scene.raycasting_scene().cast_rays(o3d.core.Tensor(rays))
    depth = hits['t_hit'].numpy()
    valid = (depth >= model.depth_min) & (depth <= model.depth_max)
    triangles = np.where(valid, hits['primitive_ids'].numpy(), 0).astype(np.intp)
    points = directions * np.where(valid, depth, np.float32(0.0))[:, None] + pose.position.astype(np.float32)
    rgb = scene.colour(triangles, hits['primitive_uvs'].numpy(), points, hits['primitive_normals'].numpy())
    rgb[~valid] = 0
    shape = (model.intrinsics.height, model.intrinsics.width)
    return rgb.reshape(*shape, 3), np.where(valid, depth, 0.0).astype(np.float32).reshape(shape)


def test_frames_rendered_in_chunks_are_the_whole_image_pipelines_to_the_bit() -> None:
    scene = builtin_scene('apartment', 0)
    camera = RgbdCamera(scene, sim_camera(width=160, height=120))  # 19 200 pixels: two chunks
    for pose in scripted_tour(scene)[:12:2]:  # turns on the spot among them
        frame, (rgb, depth) = camera.render(pose), plain_render(camera, pose)
        assert np.array_equal(frame.rgb, rgb) and np.array_equal(frame.depth, depth)
        assert np.mean(depth > 0) > 0.5  # a room, not a miss
