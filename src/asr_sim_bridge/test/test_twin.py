"""The robot twin's core: its frame tree, odometry, Nav2 planning and the order of what goes out."""

from __future__ import annotations

import numpy as np
import pytest

from asr_common.camera_mount import base_goal, camera_in_map
from asr_common.geometry import Pose, camera_pose, yaw_pitch
from asr_common.ros_convert import stamp_ns
from asr_common.tf_buffer import Transform, TransformBuffer
from asr_common.tf_listener import transform_of
from asr_robot.robot_frames import RobotFrames, camera_at
from asr_sim_bridge.bridge_core import BridgeCore
from asr_sim_bridge.twin.frames import SLOW_DRIFT, Drift, kinect_chain, tilted_mount
from asr_sim_bridge.twin.navigator import CELL, Costmap, NavError, Navigator
from asr_sim_bridge.twin.odometry import OdometryClock, along
from asr_sim_bridge.twin.params import PARAMS, twin_bridge_config, twin_frames, twin_mount
from asr_sim_bridge.twin.twin_core import MotionEnd, TwinCore

MOUNT = tilted_mount(xyz=(0.1, 0.0, 1.2), tilt=0.02)


def angle_between(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.arccos(np.clip((np.trace(a.T @ b) - 1.0) / 2.0, -1.0, 1.0)))


def twin(**changes) -> TwinCore:
    p = {name: param.default for name, param in PARAMS.items()} | {'scene': 'two_room', 'seed': 0} | changes
    mount = twin_mount(p)
    bridge = BridgeCore(twin_bridge_config(p, mount), frames=twin_frames(p), episode_id='twin', clock_start=100.0)
    return TwinCore(bridge, mount=mount, drift=SLOW_DRIFT, odom_rate=p['odom_rate'])


def reachable_goal(core: TwinCore, *, distance: float, turn: float) -> Pose:
    """A camera pose ``distance`` from the robot that the twin's Nav2 can reach, turned ``turn`` rad."""
    start = core.robot.pose
    yaw = yaw_pitch(start)[0]
    for heading in np.linspace(0.0, 2.0 * np.pi, 16, endpoint=False):
        there = start.position + distance * np.array([np.cos(heading), np.sin(heading), 0.0])
        goal = camera_pose(there, yaw=yaw + turn, pitch=0.02)
        if core.navigator.route(base_goal(goal, MOUNT)).error is NavError.NONE:
            return goal
    raise AssertionError(f'no reachable goal {distance} m from the start')


def test_the_kinect_chain_has_the_drivers_frames_and_composes_to_the_mount() -> None:
    edges = kinect_chain(MOUNT)
    assert [(e.parent, e.child) for e in edges] == [('base_link', 'camera_base'), ('camera_base', 'depth_camera_link'),
                                                    ('depth_camera_link', 'rgb_camera_link')]
    whole = edges[0].transform.then(edges[1].transform).then(edges[2].transform)
    np.testing.assert_allclose(whole.rotation, MOUNT.rotation, atol=1e-12)
    np.testing.assert_allclose(whole.translation, MOUNT.translation, atol=1e-12)
    assert angle_between(edges[1].transform.rotation, MOUNT.rotation) > 0.05  # the depth camera is tilted apart


def test_a_tilted_mount_looks_along_the_base_pitched_down() -> None:
    camera = camera_in_map(Pose(np.eye(3), np.zeros(3)), MOUNT)
    yaw, pitch = yaw_pitch(camera)
    assert yaw == pytest.approx(0.0) and pitch == pytest.approx(0.02)
    np.testing.assert_allclose(camera.rotation[:, 0], [0.0, -1.0, 0.0], atol=1e-12)  # image x: the right, no roll


def test_the_drift_grows_with_time_and_none_is_the_identity() -> None:
    later = SLOW_DRIFT.map_from_odom(50.0)
    assert angle_between(later.rotation, np.eye(3)) == pytest.approx(0.1)
    np.testing.assert_allclose(later.translation, [0.2, -0.15, 0.0])
    still = Drift().map_from_odom(50.0)
    np.testing.assert_allclose(still.rotation, np.eye(3))
    np.testing.assert_allclose(still.translation, np.zeros(3))


def test_odometry_samples_fall_on_its_own_clock_and_never_on_a_frames_stamp() -> None:
    clock = OdometryClock(rate=5.0, mount=MOUNT)
    start, end = camera_pose(np.array([0.0, 0.0, 1.2]), yaw=0.0), camera_pose(np.array([1.0, 0.0, 1.2]), yaw=0.5)
    samples = clock.step(start=start, end=end, corners=[], t0=0.0, t1=1.0)
    times = [s.seconds for s in samples]
    np.testing.assert_allclose(np.diff(times), 0.2)
    assert len(times) == 5 and all(0.0 < t < 1.0 for t in times)  # none at 0 or 1, the frames' times
    assert clock.step(start=end, end=start, corners=[], t0=1.0, t1=1.05) == []  # the next tick is at 1.074 s
    rest = clock.at_rest(pose=end, seconds=1.1)
    assert [s.seconds for s in rest] == [1.1]
    np.testing.assert_allclose(camera_in_map(rest[0].base, MOUNT).position, end.position, atol=1e-12)


def test_a_step_through_a_corner_passes_the_corner() -> None:
    start, end = camera_pose(np.zeros(3), yaw=0.0), camera_pose(np.array([1.0, 1.0, 0.0]), yaw=0.0)
    np.testing.assert_allclose(along(start, end, [np.array([1.0, 0.0, 0.0])], 0.5).position, [1.0, 0.0, 0.0])
    np.testing.assert_allclose(along(start, end, [np.array([1.0, 0.0, 0.0])], 0.75).position, [1.0, 0.5, 0.0])


def test_nav2_plans_around_a_wall_and_fails_with_its_error_codes() -> None:
    free = np.ones((40, 20), bool)
    free[20, :18] = False  # a wall across the floor with a gap at one end
    core = twin()
    start = core.robot.pose.position
    costmap = Costmap(free, origin=start[:2] - np.array([1.05, 1.05]), height=start[2])
    navigator = Navigator(core.robot, mount=MOUNT, costmap=costmap)
    beyond = camera_pose(np.array([start[0] + 2.0, start[1], start[2]]), yaw=0.0)
    route = navigator.route(base_goal(beyond, MOUNT))
    assert route.error is NavError.NONE
    assert route.waypoints[-1].position == pytest.approx(camera_in_map(base_goal(beyond, MOUNT), MOUNT).position)
    assert max(w.position[1] for w in route.waypoints) > start[1] + 0.6  # round by the gap, 0.75 m to the side
    next_door = camera_pose(start + np.array([CELL, 0.0, 0.0]), yaw=0.0)
    assert navigator.route(base_goal(next_door, MOUNT)).error is NavError.NONE  # in the cell beside the start
    free[20, :] = False
    closed = Navigator(core.robot, mount=MOUNT, costmap=Costmap(free, origin=costmap.origin, height=start[2]))
    assert closed.route(base_goal(beyond, MOUNT)).error is NavError.NO_VALID_PATH
    in_wall = camera_pose(np.array([costmap.origin[0] + 20.5 * CELL, start[1], start[2]]), yaw=0.0)
    assert closed.route(base_goal(in_wall, MOUNT)).error is NavError.GOAL_OCCUPIED
    far = camera_pose(start + np.array([50.0, 0.0, 0.0]), yaw=0.0)
    assert closed.route(base_goal(far, MOUNT)).error is NavError.GOAL_OUTSIDE_MAP


def replay_tf(outputs) -> tuple[TransformBuffer, list[dict]]:
    """What a TF listener and a frame subscriber get from ``outputs``, in the order they went out."""
    buffer, frames = TransformBuffer(), []
    for edge in kinect_chain(MOUNT):
        buffer.set_transform(parent=edge.parent, child=edge.child, stamp=0, transform=edge.transform, static=True)
    for output in outputs:
        for msg in output.tf:
            buffer.set_transform(parent=msg.header.frame_id, child=msg.child_frame_id, stamp=stamp_ns(msg.header),
                                 transform=transform_of(msg), static=False)
        for frame in output.frames:
            stamp = stamp_ns(frame['colour'].header)
            newest = buffer.newest_stamp(parent='odom', child='base_link')
            assert newest is not None and newest >= stamp  # every frame goes out after the odometry passed it
            frames.append(frame)
    return buffer, frames


def test_a_motion_goes_out_as_odometry_then_frames_and_tf_gives_each_frames_true_camera_pose() -> None:
    core = twin(odom_rate=5.0)
    outputs = [core.first_frame()]
    goal = reachable_goal(core, distance=1.5, turn=0.8)
    assert core.navigate(base_goal(goal, MOUNT)).error is NavError.NONE
    while core.moving:
        outputs.append(core.tick())
    assert outputs[-1].end is MotionEnd.REACHED and all(o.end is MotionEnd.MOVING for o in outputs[1:-1])
    buffer, frames = replay_tf(outputs)
    assert len(frames) == len(outputs)  # the first, then one per step: the last two go out together at the end
    fallback = MOUNT
    for frame in frames:
        truth = frame['ground_truth'].pose
        seen = camera_at(buffer, RobotFrames(), stamp=stamp_ns(frame['colour'].header), fallback=fallback)
        assert np.linalg.norm(seen.position - np.array([truth.position.x, truth.position.y, truth.position.z])) < 0.03
    end = core.robot.pose
    assert np.linalg.norm(end.position - goal.position) < 0.05 and angle_between(end.rotation, goal.rotation) < 0.05


def test_the_odometry_drifts_from_the_truth_while_map_to_odom_makes_up_for_it() -> None:
    core = twin()
    core.first_frame()
    assert core.navigate(base_goal(reachable_goal(core, distance=1.5, turn=0.0), MOUNT)).error is NavError.NONE
    outputs = []
    while core.moving:
        outputs.append(core.tick())
    last = outputs[-1].odometry[-1]
    seconds = stamp_ns(last.header) / 1e9 - 100.0
    odom_base = Transform(np.eye(3), np.array([last.pose.pose.position.x, last.pose.pose.position.y, 0.0]))
    truth = core.robot.pose
    true_base = truth.position - truth.rotation @ MOUNT.rotation.T @ MOUNT.translation
    drifted = SLOW_DRIFT.map_from_odom(seconds).then(odom_base).translation
    assert np.linalg.norm(odom_base.translation[:2] - true_base[:2]) > 0.005  # odometry alone is off
    assert drifted[:2] == pytest.approx(true_base[:2], abs=1e-6)


def test_a_new_motion_is_not_over_until_its_own_last_step_though_the_one_before_ended_reached() -> None:
    core = twin()
    core.first_frame()
    assert core.navigate(base_goal(reachable_goal(core, distance=0.6, turn=0.0), MOUNT)).error is NavError.NONE
    first = core.motion
    while core.moving:
        core.tick()
    assert core.ended(first).end is MotionEnd.REACHED
    assert core.navigate(base_goal(reachable_goal(core, distance=0.9, turn=0.0), MOUNT)).error is NavError.NONE
    second = core.motion
    assert second == first + 1 and core.ended(second) is None  # the earlier end is not the new motion's
    ends = []
    while core.moving:
        output = core.tick()
        ends.append(core.ended(second))
    assert ends[-1] is output and output.end is MotionEnd.REACHED and all(end is None for end in ends[:-1])


def test_the_twins_images_go_out_through_the_kinects_lens() -> None:
    core = twin()
    frame = core.first_frame().frames[0]
    info = frame['colour_info']
    assert info.distortion_model == 'rational_polynomial' and len(info.d) == 8 and any(info.d)
    assert (frame['colour'].encoding, frame['depth'].encoding) == ('bgra8', '16UC1')
    assert stamp_ns(frame['depth'].header) - stamp_ns(frame['colour'].header) == 4_000_000
    assert frame['colour'].header.frame_id == 'rgb_camera_link'


def test_nav2_turns_the_base_on_the_spot_and_a_goal_where_it_stands_succeeds_at_once() -> None:
    core = twin()
    core.first_frame()
    start = core.robot.pose
    yaw, pitch = yaw_pitch(start)
    assert core.navigate(base_goal(start, MOUNT)).waypoints == [] and not core.moving
    turn = camera_pose(start.position, yaw=yaw + 0.9, pitch=pitch)
    assert core.navigate(base_goal(turn, MOUNT)).error is NavError.NONE
    frames = 0
    while core.moving:
        frames += len(core.tick().frames)
    assert frames == 3  # one per turn_step of 0.3 rad
    assert angle_between(core.robot.pose.rotation, turn.rotation) < 1e-6


def test_the_odometrys_twist_turns_with_the_base_and_is_still_once_it_stops() -> None:
    core = twin()
    core.first_frame()
    start = core.robot.pose
    yaw, pitch = yaw_pitch(start)
    assert core.navigate(base_goal(camera_pose(start.position, yaw=yaw + 0.9, pitch=pitch), MOUNT)).error \
        is NavError.NONE
    odometry = []
    while core.moving:
        odometry += core.tick().odometry
    turning, stopped = odometry[:-1], odometry[-1].twist.twist
    assert all(msg.twist.twist.angular.z > 0.1 for msg in turning if msg is not odometry[0]) and len(turning) > 2
    assert (stopped.angular.z, stopped.linear.x, stopped.linear.y) == (0.0, 0.0, 0.0)


def test_the_standing_cameras_frame_goes_out_again_stamped_now_with_the_base_at_rest() -> None:
    core = twin()
    first = stamp_ns(core.first_frame().frames[0]['colour'].header)
    assert core.again().frames == []  # no time has passed
    core.wait(1.5)
    again = core.again()
    frame = again.frames[0]
    assert stamp_ns(frame['colour'].header) == first + 1_500_000_000
    assert stamp_ns(frame['depth'].header) - stamp_ns(frame['colour'].header) == 4_000_000  # still apart
    assert stamp_ns(frame['ground_truth'].header) == stamp_ns(frame['colour'].header)
    assert stamp_ns(again.odometry[-1].header) == stamp_ns(frame['colour'].header)  # TF covers it
