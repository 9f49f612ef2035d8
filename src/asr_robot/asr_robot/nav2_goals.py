"""Base goals to Nav2 through its ``navigate_to_pose`` action, each known by its id.

A new goal supersedes the one before: that one is canceled (Nav2 would abort it anyway when the
new one preempts it, and a canceled goal frees the base at once). What Nav2 answers, its feedback
and each goal's end reach the caller as events with the goal's id, so that a superseded goal's end
cannot be taken for the current one's.
"""

from __future__ import annotations

import uuid
from collections.abc import Callable
from typing import TYPE_CHECKING, NamedTuple

from nav2_msgs.action import NavigateToPose
from rclpy.action import ActionClient
from unique_identifier_msgs.msg import UUID

if TYPE_CHECKING:
    from geometry_msgs.msg import PoseStamped
    from rclpy.action.client import ClientGoalHandle
    from rclpy.node import Node


class GoalEvents(NamedTuple):
    """What the sender reports, each with the goal's id (16 bytes)."""

    response: Callable[[bytes, bool], None]  # accepted or not
    feedback: Callable[[bytes, float, int], None]  # distance remaining (m), recoveries so far
    result: Callable[[bytes, int, int, str], None]  # GoalStatus code, NavigateToPose error_code and error_msg


class Nav2Goals:
    """Sends base goals on ``action``; ``events`` hears what becomes of them."""

    def __init__(self, node: Node, *, action: str, behavior_tree: str, events: GoalEvents) -> None:
        self._client = ActionClient(node, NavigateToPose, action)
        self._behavior_tree = behavior_tree
        self._events = events
        self._newest: bytes | None = None
        self._current: ClientGoalHandle | None = None

    def ready(self) -> bool:
        """Whether Nav2's action server is there."""
        return self._client.server_is_ready()

    def send(self, pose: PoseStamped) -> bytes:
        """Send a base goal, canceling the one it supersedes; its id."""
        goal_id = uuid.uuid4().bytes
        self._newest = goal_id
        if self._current is not None:
            self._current.cancel_goal_async()
            self._current = None
        goal = NavigateToPose.Goal(pose=pose, behavior_tree=self._behavior_tree)
        future = self._client.send_goal_async(goal, feedback_callback=self._on_feedback,
                                              goal_uuid=UUID(uuid=list(goal_id)))
        future.add_done_callback(lambda done: self._on_response(goal_id, done.result()))
        return goal_id

    def _on_response(self, goal_id: bytes, handle: ClientGoalHandle) -> None:
        self._events.response(goal_id, handle.accepted)
        if not handle.accepted:
            return
        if goal_id == self._newest:
            self._current = handle
        else:  # superseded while Nav2 was answering
            handle.cancel_goal_async()
        handle.get_result_async().add_done_callback(lambda done: self._on_result(goal_id, done.result()))

    def _on_feedback(self, message) -> None:
        feedback = message.feedback
        self._events.feedback(bytes(message.goal_id.uuid), float(feedback.distance_remaining),
                              int(feedback.number_of_recoveries))

    def _on_result(self, goal_id: bytes, response) -> None:
        if self._current is not None and bytes(self._current.goal_id.uuid) == goal_id:
            self._current = None
        self._events.result(goal_id, response.status, response.result.error_code, response.result.error_msg)
