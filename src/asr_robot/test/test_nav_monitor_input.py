"""What the Nav2 monitor does with input it cannot use (found by test/test_fuzz_nav_monitor.py over DDS)."""

from __future__ import annotations

import math

import numpy as np
from asr_msgs.msg import EpisodeStatus
from std_msgs.msg import Header

from asr_robot.nav_monitor import MonitorConfig, NavMonitor, goal_problem, position_problem, unknown_codes

UNIT = [0.0, 0.0, 0.0, 1.0]


def test_a_goal_nav2_cannot_follow_ends_its_motion_at_once_as_rejected() -> None:
    assert goal_problem([1.0, 2.0, 0.0], UNIT) is None
    assert goal_problem([1.0, 2.0, 0.0], [0.0, 0.0, 0.5, 3.0]) is None  # not unit: Nav2 normalises it
    assert 'not finite' in goal_problem([math.nan, 0.0, 0.0], UNIT)
    assert 'from the origin' in goal_problem([1e30, 0.0, 0.0], UNIT)
    assert 'quaternion' in goal_problem([0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0])
    assert 'quaternion' in goal_problem([0.0, 0.0, 0.0], [0.0, math.inf, 0.0, 1.0])
    monitor = NavMonitor(MonitorConfig())
    monitor.on_goal(now_s=0.0)
    line = monitor.on_goal(now_s=1.0, problem='its position is not finite')
    assert line == 'Motion 2 over: goal 2 refused: its position is not finite'
    status = monitor.status(Header())
    assert (status.motions, status.motion, status.last_outcome) == (
        2, EpisodeStatus.MOTION_IDLE, EpisodeStatus.OUTCOME_REJECTED)


def test_odometry_far_away_does_not_count_into_the_path() -> None:
    monitor = NavMonitor(MonitorConfig())
    monitor.on_odom(np.zeros(3), now_s=0.0)
    assert monitor.on_odom(np.array([1.7e308, 0.0, 0.0]), now_s=1.0) is None
    monitor.on_odom(np.array([-1.7e308, 0.0, 0.0]), now_s=2.0)  # before: a path length of inf
    monitor.on_odom(np.array([3.0, 4.0, 0.0]), now_s=3.0)
    assert monitor.path_length == 5.0
    assert position_problem([9e5, 0.0, 0.0]) is None and position_problem([2e6, 0.0, 0.0])


def test_a_map_update_of_another_episode_or_of_fewer_keyframes_is_not_taken() -> None:
    monitor = NavMonitor(MonitorConfig(episode_id='robot', frame_budget=10))
    assert monitor.frames_problem(3, '') is None and monitor.frames_problem(3, 'robot') is None
    assert "episode 'other'" in monitor.frames_problem(3, 'other')
    monitor.on_frames(3)
    assert 'fewer than the 3' in monitor.frames_problem(0, 'robot')
    assert unknown_codes([(b'a', 4), (b'b', 42), (b'c', -3), (b'd', 42)]) == [-3, 42]
