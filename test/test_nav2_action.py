"""nav_monitor over DDS against a navigate_to_pose action server: base goals, feedback, a rejected goal, a goal
superseded (canceled) whose end does not end the next motion, and an aborted goal with Nav2's error."""

from __future__ import annotations

import math
import sys
import threading
from pathlib import Path

import pytest
import rclpy
from asr_msgs.msg import EpisodeStatus
from geometry_msgs.msg import PoseStamped
from nav2_msgs.action import NavigateToPose
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import MultiThreadedExecutor

sys.path.insert(0, str(Path(__file__).resolve().parent / 'support'))
from processes import start, stop, wait_for_text  # noqa: E402

from asr_common import node_runtime  # noqa: E402
from asr_common.geometry import camera_pose  # noqa: E402
from asr_common.ros_convert import pose_from_msg, pose_msg  # noqa: E402

WAIT_S = 60.0
# What the server does with each goal, in the order they come.
PLANS = ['succeed', 'reject', 'hold', 'abort']


class Nav2Script:
    """A navigate_to_pose server that follows PLANS, and what the test watches."""

    def __init__(self) -> None:
        self.node = rclpy.create_node('nav2_script')
        group = ReentrantCallbackGroup()
        self.changed = threading.Condition()
        self.goals: list[PoseStamped] = []  # base goals as the server got them
        self.cancels = 0
        self.statuses: list[EpisodeStatus] = []
        self.base_goals: list[PoseStamped] = []
        self._server = ActionServer(self.node, NavigateToPose, 'navigate_to_pose', execute_callback=self._execute,
                                    goal_callback=self._on_goal, cancel_callback=self._on_cancel,
                                    callback_group=group)
        latched = node_runtime.reliable_latched(100)
        self.node.create_subscription(EpisodeStatus, 'episode_status', lambda m: self._note(self.statuses, m), latched,
                                      callback_group=group)
        self.node.create_subscription(PoseStamped, 'base_goal', lambda m: self._note(self.base_goals, m), latched,
                                      callback_group=group)
        self.views = self.node.create_publisher(PoseStamped, 'goal', latched)

    def _note(self, into: list, item) -> None:
        with self.changed:
            into.append(item)
            self.changed.notify_all()

    def _on_goal(self, request) -> GoalResponse:
        self._note(self.goals, request.pose)
        return GoalResponse.REJECT if PLANS[len(self.goals) - 1] == 'reject' else GoalResponse.ACCEPT

    def _on_cancel(self, _handle) -> CancelResponse:
        with self.changed:
            self.cancels += 1
            self.changed.notify_all()
        return CancelResponse.ACCEPT

    def _execute(self, handle) -> NavigateToPose.Result:
        plan = PLANS[len(self.goals) - 1]
        if plan == 'hold':  # until the goal that supersedes it cancels it
            self.wait_for(lambda: handle.is_cancel_requested, 'the cancel of the held goal')
            handle.canceled()
            return NavigateToPose.Result()
        handle.publish_feedback(NavigateToPose.Feedback(distance_remaining=2.5, number_of_recoveries=1))
        if plan == 'abort':
            handle.abort()
            return NavigateToPose.Result(error_code=104, error_msg='no valid path')
        self.wait_for(lambda: any('2.50 m to go' in s.message for s in self.statuses), 'the feedback in the status')
        handle.succeed()
        return NavigateToPose.Result()

    def wait_for(self, predicate, what: str) -> None:
        with self.changed:
            assert self.changed.wait_for(predicate, timeout=WAIT_S), f'timed out waiting for {what}'


@pytest.fixture
def nav2():
    rclpy.init()
    script = Nav2Script()
    executor = MultiThreadedExecutor(num_threads=4)
    executor.add_node(script.node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    yield script
    executor.shutdown()
    script.node.destroy_node()
    rclpy.try_shutdown()
    spinner.join(timeout=10)


def view(x: float, y: float, yaw: float) -> PoseStamped:
    msg = PoseStamped()
    msg.header.frame_id = 'map'
    msg.pose = pose_msg(camera_pose([x, y, 1.2], yaw=yaw))
    return msg


def motion_over(script: Nav2Script, motions: int):
    return lambda: any(s.motions == motions and s.motion == EpisodeStatus.MOTION_IDLE for s in script.statuses)


def first_motion(script: Nav2Script, node) -> EpisodeStatus:
    """Once nav_monitor is up, send it a view and wait for the end of that motion; the status that ended it."""
    wait_for_text(node, 'goals to Nav2 by action')
    script.wait_for(lambda: script.views.get_subscription_count() > 0 and script.statuses, 'nav_monitor')
    script.views.publish(view(1.0, 2.0, 0.5))
    script.wait_for(motion_over(script, 1), 'the end of motion 1')
    return script.statuses[-1]


def test_goals_through_the_action_are_base_poses_and_only_a_motions_own_goal_ends_it(tmp_path: Path, nav2) -> None:
    node = start(['nav_monitor', '--ros-args', '-p', 'settle_timeout:=0.0', '-p', 'stuck_timeout:=1000.0'],
                 log=tmp_path / 'nav_monitor.log')
    try:
        assert first_motion(nav2, node).last_outcome == EpisodeStatus.OUTCOME_REACHED
        base = pose_from_msg(nav2.goals[0].pose)
        assert nav2.goals[0].header.frame_id == 'map' and list(base.position) == pytest.approx([1.0, 2.0, 0.0])
        assert math.atan2(base.rotation[1, 0], base.rotation[0, 0]) == pytest.approx(0.5)  # the base turned, no more
        assert base.rotation[2, 2] == pytest.approx(1.0)

        nav2.views.publish(view(3.0, 0.0, 0.0))
        nav2.wait_for(motion_over(nav2, 2), 'the end of motion 2')
        assert nav2.statuses[-1].last_outcome == EpisodeStatus.OUTCOME_REJECTED
        wait_for_text(node, 'goal 2 rejected by Nav2')

        nav2.views.publish(view(0.0, 3.0, 1.0))  # held by Nav2 ...
        nav2.wait_for(lambda: len(nav2.goals) == 3, 'goal 3 at Nav2')
        nav2.views.publish(view(0.0, 4.0, 1.0))  # ... until this one supersedes it
        nav2.wait_for(motion_over(nav2, 4), 'the end of motion 4')
        assert nav2.cancels == 1
        ended = [s for s in nav2.statuses if s.motion == EpisodeStatus.MOTION_IDLE]
        assert [s.motions for s in ended].count(3) == 0  # goal 3's cancel ended neither motion 3 nor 4
        assert ended[-1].last_outcome == EpisodeStatus.OUTCOME_BLOCKED
        assert ended[-1].message == 'the goal was aborted by Nav2 (error 104: no valid path)'
    finally:
        assert stop(node) == 0, node.output()
    assert len(nav2.base_goals) == 4 and nav2.base_goals[0].pose == nav2.goals[0].pose  # the rejected one too


def test_a_goal_without_an_action_server_ends_its_motion_as_rejected(tmp_path: Path, nav2) -> None:
    node = start(['nav_monitor', '--ros-args', '-p', 'navigate_action:=no_nav2_here'],
                 log=tmp_path / 'nav_monitor.log')
    try:
        status = first_motion(nav2, node)
        assert status.last_outcome == EpisodeStatus.OUTCOME_REJECTED
        assert "Nav2's no_nav2_here action server is not there" in status.message
    finally:
        assert stop(node) == 0, node.output()
    assert not nav2.goals
