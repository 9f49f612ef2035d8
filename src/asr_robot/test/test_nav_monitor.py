"""A real robot's episode status from Nav2's action status, the odometry and the mapping's keyframes."""

from __future__ import annotations

import numpy as np
from asr_msgs.msg import EpisodeStatus
from std_msgs.msg import Header

from asr_robot.nav_monitor import GOAL_ABORTED, GOAL_SUCCEEDED, MonitorConfig, NavMonitor

EXECUTING = 2


def test_a_goal_moves_until_nav2_reports_it_succeeded() -> None:
    monitor = NavMonitor(MonitorConfig(frame_budget=10, settle_timeout_s=0.0))
    old = (b'old', GOAL_SUCCEEDED)
    assert monitor.on_nav_status([old], now_s=0.0) is None  # over before our motion: not ours
    monitor.on_goal(now_s=1.0)
    status = monitor.status(Header())
    assert (status.motion, status.motions, status.last_outcome) == (
        EpisodeStatus.MOTION_MOVING, 1, EpisodeStatus.OUTCOME_NONE)
    assert monitor.on_nav_status([old, (b'new', EXECUTING)], now_s=2.0) is None
    assert 'reached' in monitor.on_nav_status([old, (b'new', GOAL_SUCCEEDED)], now_s=3.0)
    status = monitor.status(Header())
    assert (status.motion, status.last_outcome) == (EpisodeStatus.MOTION_IDLE, EpisodeStatus.OUTCOME_REACHED)
    monitor.on_goal(now_s=4.0)
    assert monitor.on_nav_status([old, (b'new', GOAL_SUCCEEDED)], now_s=4.5) is None  # the last goal's, again
    assert 'aborted' in monitor.on_nav_status([(b'third', GOAL_ABORTED)], now_s=5.0)
    assert monitor.status(Header()).last_outcome == EpisodeStatus.OUTCOME_BLOCKED


def test_odometry_sums_the_path_and_a_robot_without_progress_is_stuck() -> None:
    monitor = NavMonitor(MonitorConfig(stuck_timeout_s=5.0, stuck_distance=0.1))
    monitor.on_odom(np.zeros(3), now_s=0.0)
    monitor.on_goal(now_s=0.0)
    for t in range(1, 4):
        assert monitor.on_odom(np.array([0.5 * t, 0.0, 0.0]), now_s=float(t)) is None
    assert monitor.path_length == 1.5
    assert monitor.on_odom(np.array([1.52, 0.0, 0.0]), now_s=7.0) is None  # 4 s since progress
    assert 'stuck' in monitor.tick(now_s=8.5)
    assert monitor.status(Header()).last_outcome == EpisodeStatus.OUTCOME_BLOCKED
    monitor.on_goal(now_s=10.0)  # no odometry at all while moving is no progress either
    assert monitor.tick(now_s=14.0) is None and 'stuck' in monitor.tick(now_s=15.5)
    assert monitor.on_odom(np.array([np.nan, 0.0, 0.0]), now_s=16.0) is None and monitor.path_length > 1.5


def test_the_budget_counts_the_mapping_nodes_keyframes() -> None:
    monitor = NavMonitor(MonitorConfig(frame_budget=3))
    monitor.on_goal(now_s=0.0)
    assert monitor.on_frames(0) is None and '2 keyframes of 3' in monitor.on_frames(2)
    assert 'budget of 3 frames is spent' in monitor.on_frames(3)
    status = monitor.status(Header())
    assert status.done and status.done_reason == EpisodeStatus.REASON_BUDGET
    assert (status.motion, status.last_outcome, status.frames_used) == (
        EpisodeStatus.MOTION_IDLE, EpisodeStatus.OUTCOME_BUDGET, 3)


def test_an_ended_goal_is_over_once_the_map_has_the_frames_taken_where_the_base_stopped() -> None:
    monitor = NavMonitor(MonitorConfig(frame_budget=10, settle_timeout_s=2.0))
    monitor.on_odom(np.zeros(3), now_s=0.0, stamp_ns=1_000)
    monitor.on_goal(now_s=0.0)
    monitor.on_odom(np.array([0.1, 0.0, 0.0]), now_s=0.5, stamp_ns=3_000, speed=0.5)
    assert monitor.on_nav_status([(b'a', GOAL_SUCCEEDED)], now_s=1.1) is None  # Nav2 first: still moving
    assert monitor.status(Header()).motion == EpisodeStatus.MOTION_MOVING
    assert monitor.on_frames(1, stamp_ns=4_000) == '1 keyframes of 10'  # a frame from before the stop
    assert monitor.on_odom(np.array([0.3, 0.0, 0.0]), now_s=1.2, stamp_ns=5_000) is None  # the stop, come late
    assert monitor.on_frames(2, stamp_ns=5_000) == '2 keyframes of 10'  # one message at the stop is no rest yet
    assert monitor.on_odom(np.array([0.301, 0.0, 0.0]), now_s=1.3, stamp_ns=6_000) is None
    assert monitor.on_odom(np.array([0.301, 0.0, 0.0]), now_s=1.4, stamp_ns=7_000) == (
        'Motion 1 over: the goal was reached')
    status = monitor.status(Header())
    assert (status.motion, status.last_outcome, status.frames_used) == (
        EpisodeStatus.MOTION_IDLE, EpisodeStatus.OUTCOME_REACHED, 2)


def test_odometry_that_lags_behind_nav2s_word_does_not_end_a_goal_on_a_frame_taken_on_the_way() -> None:
    monitor = NavMonitor(MonitorConfig(frame_budget=10, settle_timeout_s=2.0))
    monitor.on_odom(np.zeros(3), now_s=0.0, stamp_ns=1_000)
    monitor.on_odom(np.zeros(3), now_s=0.1, stamp_ns=2_000)  # standing before the goal
    monitor.on_goal(now_s=0.2)
    assert monitor.on_nav_status([(b'a', GOAL_SUCCEEDED)], now_s=1.0) is None  # no odometry of the motion yet
    assert monitor.on_frames(1, stamp_ns=3_000) == '1 keyframes of 10'  # taken on the way
    for stamp, x in ((3_000, 0.15), (4_000, 0.3), (5_000, 0.3), (6_000, 0.3)):  # a driver without twist
        line = monitor.on_odom(np.array([x, 0.0, 0.0]), now_s=1.1, stamp_ns=stamp)
    assert line is None and monitor.status(Header()).motion == EpisodeStatus.MOTION_MOVING
    assert monitor.on_frames(2, stamp_ns=4_000) == '2 keyframes of 10; Motion 1 over: the goal was reached'


def test_a_goal_that_stopped_where_no_keyframe_was_due_is_over_once_mapping_took_that_frame_in() -> None:
    monitor = NavMonitor(MonitorConfig(frame_budget=10, settle_timeout_s=2.0))
    monitor.on_odom(np.zeros(3), now_s=0.0, stamp_ns=1_000)
    monitor.on_goal(now_s=0.0)
    monitor.on_odom(np.array([0.1, 0.0, 0.0]), now_s=0.1, stamp_ns=2_000, speed=0.4)
    monitor.on_odom(np.array([0.2, 0.0, 0.0]), now_s=0.2, stamp_ns=3_000)
    monitor.on_odom(np.array([0.2, 0.0, 0.0]), now_s=0.3, stamp_ns=4_000)
    monitor.on_odom(np.array([0.2, 0.0, 0.0]), now_s=0.4, stamp_ns=5_000)
    assert monitor.on_nav_status([(b'a', GOAL_SUCCEEDED)], now_s=0.4) is None
    assert monitor.on_frames(1, stamp_ns=2_000, seen_ns=2_000) == '1 keyframes of 10'  # taken on the way
    assert monitor.on_frames(1, stamp_ns=2_000, seen_ns=3_000) == 'Motion 1 over: the goal was reached'


def test_an_ended_goal_without_a_keyframe_where_it_stopped_is_over_after_the_settle_timeout() -> None:
    monitor = NavMonitor(MonitorConfig(frame_budget=10, settle_timeout_s=2.0))
    monitor.on_goal(now_s=0.0)
    monitor.on_odom(np.zeros(3), now_s=0.5, stamp_ns=9_000)
    assert monitor.on_nav_status([(b'a', GOAL_ABORTED)], now_s=1.0) is None
    assert monitor.on_nav_status([(b'a', GOAL_ABORTED)], now_s=2.5) is None  # the same word again: no new wait
    assert monitor.tick(now_s=2.9) is None and 'aborted' in monitor.tick(now_s=3.0)
    assert monitor.status(Header()).last_outcome == EpisodeStatus.OUTCOME_BLOCKED
    monitor.on_goal(now_s=4.0)  # a new goal while one settles drops the wait
    monitor.on_nav_status([(b'b', GOAL_SUCCEEDED)], now_s=4.5)
    monitor.on_goal(now_s=4.6)
    assert monitor.tick(now_s=7.0) is None and monitor.status(Header()).motion == EpisodeStatus.MOTION_MOVING


def test_a_preempted_goals_abort_does_not_end_the_motion_of_the_goal_that_preempted_it() -> None:
    monitor = NavMonitor(MonitorConfig(frame_budget=10, settle_timeout_s=0.0, stuck_timeout_s=5.0))
    monitor.on_goal(now_s=0.0)
    monitor.on_nav_status([(b'first', EXECUTING)], now_s=0.5)
    assert 'stuck' in monitor.tick(now_s=6.0)  # the base made no progress; the policy sends another goal
    monitor.on_goal(now_s=6.1)
    assert monitor.on_nav_status([(b'first', GOAL_ABORTED), (b'second', EXECUTING)], now_s=6.2) is None
    assert monitor.status(Header()).motion == EpisodeStatus.MOTION_MOVING
    assert 'reached' in monitor.on_nav_status([(b'first', GOAL_ABORTED), (b'second', GOAL_SUCCEEDED)], now_s=8.0)


def test_through_the_action_only_the_motions_own_goal_ends_it_and_its_error_is_in_the_status() -> None:
    monitor = NavMonitor(MonitorConfig(frame_budget=10, settle_timeout_s=0.0))
    monitor.on_goal(now_s=0.0, goal_id=b'one')
    monitor.on_goal(now_s=1.0, goal_id=b'two')  # a new decision supersedes goal one
    assert monitor.on_goal_result(b'one', GOAL_ABORTED, now_s=1.1) is None
    monitor.on_feedback(b'two', distance_remaining=1.234, recoveries=1)
    assert monitor.status(Header()).message == 'goal 2: 1.23 m to go, 1 recoveries'
    monitor.on_feedback(b'one', distance_remaining=9.0, recoveries=0)  # not the motion's goal
    assert '1.23 m' in monitor.status(Header()).message
    line = monitor.on_goal_result(b'two', GOAL_ABORTED, now_s=2.0, error_code=104, error_msg='no valid path')
    assert line == 'Motion 2 over: the goal was aborted by Nav2 (error 104: no valid path)'
    assert monitor.status(Header()).last_outcome == EpisodeStatus.OUTCOME_BLOCKED


def test_a_goal_nav2s_planner_fails_is_refused_and_one_its_controller_fails_is_blocked() -> None:
    monitor = NavMonitor(MonitorConfig(frame_budget=10, settle_timeout_s=0.0))
    monitor.on_goal(now_s=0.0, goal_id=b'one')
    line = monitor.on_goal_result(b'one', GOAL_ABORTED, now_s=1.0, error_code=206, error_msg='the goal is occupied')
    assert line == "Motion 1 over: the goal was refused by Nav2's planner (error 206: the goal is occupied)"
    assert monitor.status(Header()).last_outcome == EpisodeStatus.OUTCOME_REJECTED
    monitor.on_goal(now_s=2.0, goal_id=b'two')
    monitor.on_goal_result(b'two', GOAL_ABORTED, now_s=3.0, error_code=105, error_msg='no progress')
    assert monitor.status(Header()).last_outcome == EpisodeStatus.OUTCOME_BLOCKED


def test_a_goal_nav2_rejects_ends_its_motion_as_rejected() -> None:
    monitor = NavMonitor(MonitorConfig(frame_budget=10))
    monitor.on_goal(now_s=0.0, goal_id=b'one')
    assert monitor.on_goal_response(b'other', accepted=False) is None
    assert monitor.on_goal_response(b'one', accepted=True) is None
    monitor.on_goal(now_s=1.0, goal_id=b'two')
    assert monitor.on_goal_response(b'two', accepted=False) == 'Motion 2 over: goal 2 rejected by Nav2'
    status = monitor.status(Header())
    assert (status.motion, status.last_outcome) == (EpisodeStatus.MOTION_IDLE, EpisodeStatus.OUTCOME_REJECTED)
