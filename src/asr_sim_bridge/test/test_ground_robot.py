"""The simulated ground robot takes only the camera poses of its reach: height over a floor, pitch, steps, body."""

from __future__ import annotations

import numpy as np
import pytest

from asr_common.geometry import camera_pose, yaw_pitch
from asr_common.ground_reach import GroundReach
from asr_sim_bridge.sim.builtin_scenes import STOREY, builtin_scene
from asr_sim_bridge.sim.episode import SimRobot
from asr_sim_bridge.sim.layout import SLAB, STEP_RISE, STEP_RUN
from asr_sim_bridge.sim.robot import SIM_MOTION, CollisionChecker, Mode, ground_checker

REACH = GroundReach()
TWO_ROOM = builtin_scene('two_room', 0)
DESK = (np.array([5.71, 0.08, 0.0]), np.array([6.54, 0.83, 0.75]))  # two_room seed 0's desk, clutter on its top


def ground_robot(scene, *, reach: GroundReach = REACH, base: bool = True) -> SimRobot:
    checker = ground_checker(scene, reach) if base else CollisionChecker(scene)
    return SimRobot(checker, profile=SIM_MOTION, mode=Mode.GROUND, frame_budget=1000, reach=reach)


def test_a_goal_over_the_desk_is_refused_for_the_base_not_the_camera() -> None:
    over_the_desk = camera_pose(np.array([6.1, 0.45, 1.2]), yaw=0.0)
    assert 'inside an obstacle' in ground_robot(TWO_ROOM).check_goal(over_the_desk)
    assert ground_robot(TWO_ROOM, base=False).check_goal(over_the_desk) == ''  # the camera alone is clear of it


def test_the_desks_top_is_a_place_to_stand_but_no_step_reaches_it() -> None:
    robot = ground_robot(TWO_ROOM)
    on_the_desk = camera_pose(np.array([6.4, 0.7, DESK[1][2] + REACH.camera_height]), yaw=0.0)
    assert robot.check_goal(on_the_desk) == ''
    assert 'no floor under' in robot.plan([on_the_desk]).problem  # no step climbs 0.75 m
    outcome = robot.follow([on_the_desk])
    assert not outcome.reached  # (its base meets the desk's side before that)
    assert all(s.pose.position[2] == pytest.approx(REACH.camera_height) for s in outcome.steps)


def test_a_goal_not_camera_height_above_a_floor_is_refused() -> None:
    start = TWO_ROOM.start_pose.position
    for height in (0.6, 2.0):
        reason = ground_robot(TWO_ROOM).check_goal(camera_pose(np.array([*start[:2], height]), yaw=0.0))
        assert '1.2 m above a floor' in reason


def test_the_camera_pitches_within_the_reach() -> None:
    robot = ground_robot(TWO_ROOM, reach=REACH._replace(pitch_min=-0.1, pitch_max=0.2))
    start = TWO_ROOM.start_pose.position
    steps = robot.follow([camera_pose(start + np.array([0.0, 0.9, 0.0]), yaw=0.5, pitch=1.0)]).steps
    assert steps and [yaw_pitch(s.pose)[1] for s in steps] == pytest.approx([0.2] * len(steps))
    assert ground_robot(TWO_ROOM).reach.clamp_pitch(-2.0) == REACH.pitch_min


def test_a_ground_robot_climbs_the_stairs() -> None:
    scene = builtin_scene('two_storey', 0)
    hole = scene.doors[0]  # the stairwell opening comes first
    y = (hole.low[1] + hole.high[1]) / 2
    foot = np.array([hole.low[0] - 0.3, y, 1.2])  # on the landing before the first step
    top = np.array([hole.high[0] - 0.13, y, hole.high[2] + 1.2])  # the last step, flush with the upper floor
    off = top + np.array([0.0, hole.high[1] - y + 0.5, 0.0])  # and off it onto the upper floor
    robot = ground_robot(scene)
    robot.reset(camera_pose(foot, yaw=0.0))
    outcome = robot.follow([camera_pose(top, yaw=0.0), camera_pose(off, yaw=np.pi / 2)])
    assert outcome.reached, outcome.reason
    heights = np.array([s.pose.position[2] for s in outcome.steps])
    assert heights[-1] == pytest.approx(off[2], abs=0.01)
    assert np.all(np.diff(heights) <= robot.reach.max_climb + 1e-9)  # climbs step by step, never jumps


def test_a_goal_upstairs_is_not_reached_by_walking_under_it() -> None:
    scene = builtin_scene('two_storey', 0)
    hole = scene.doors[0]
    upstairs = camera_pose(np.array([hole.high[0] + 1.5, hole.high[1] + 1.0, hole.high[2] + 1.2]), yaw=0.0)
    robot = ground_robot(scene)
    robot.reset(camera_pose(np.array([upstairs.position[0], upstairs.position[1] - 0.6, 1.2]), yaw=0.0))
    outcome = robot.follow([upstairs])  # straight up through the ceiling: no stairs on the way
    assert not outcome.reached and outcome.reason
    assert all(s.pose.position[2] == pytest.approx(1.2) for s in outcome.steps)


def test_no_step_from_a_high_tread_goes_sideways_under_the_upper_floors_edge() -> None:
    """From the tread whose top lies a step below the upper floor's slab (its underside within a step's reach, its
    top beyond it), a step off the flight's side would put the base into the slab's edge."""
    scene = builtin_scene('two_storey', 0)
    hole = scene.doors[0]  # the stairwell opening: x0 - 0.1 to the flight's end, the flight's width
    treads = int(np.ceil(STOREY / STEP_RISE))
    rise = STOREY / treads
    k = next(k for k in range(1, treads) if STOREY - SLAB < k * rise + REACH.max_climb < STOREY)
    x = hole.low[0] + 0.1 + (k - 0.5) * STEP_RUN
    on_the_tread = np.array([x, hole.high[1] - 0.15, k * rise + REACH.camera_height])
    robot = ground_robot(scene)
    robot.reset(camera_pose(on_the_tread, yaw=np.pi / 2))
    beside = camera_pose(on_the_tread + np.array([0.0, 0.3, 0.0]), yaw=np.pi / 2)
    back = camera_pose(on_the_tread, yaw=np.pi / 2)  # a path out and back: its goal is the tread itself
    assert 'no floor under' in robot.plan([beside, back]).problem
