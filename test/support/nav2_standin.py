"""A stand-in for Nav2 in tests: takes goal_pose, moves the simulated robot there, reports as Nav2's action does.

Each goal on ``goal_pose`` is forwarded to the bridge's own goal topic and becomes a goal of
``navigate_to_pose/_action/status`` (action_msgs/GoalStatusArray, reliable, transient local, the
last array): EXECUTING, then SUCCEEDED when the bridge reports the motion reached, ABORTED when
it was blocked, refused or stopped by the budget.
"""

from __future__ import annotations

import argparse
import uuid

import rclpy
from action_msgs.msg import GoalInfo, GoalStatus, GoalStatusArray
from asr_msgs.msg import EpisodeStatus
from geometry_msgs.msg import PoseStamped
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

LATCHED = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
ACTION_STATUS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


class Nav2StandIn:
    def __init__(self, *, sim_goal: str, sim_status: str) -> None:
        self.node = rclpy.create_node('nav2_standin')
        self.node.create_subscription(PoseStamped, 'goal_pose', self._on_goal, LATCHED)
        self.node.create_subscription(EpisodeStatus, sim_status, self._on_status, LATCHED)
        self._forward = self.node.create_publisher(PoseStamped, sim_goal, LATCHED)
        self._status = self.node.create_publisher(GoalStatusArray, 'navigate_to_pose/_action/status', ACTION_STATUS)
        self._goals: list[GoalStatus] = []
        self._motions_at_goal = 0
        self._last: EpisodeStatus | None = None

    def _on_goal(self, goal: PoseStamped) -> None:
        self._motions_at_goal = (self._last.motions if self._last else 0) + 1
        info = GoalInfo(stamp=self.node.get_clock().now().to_msg())
        info.goal_id.uuid = list(uuid.uuid4().bytes)
        self._goals = [*self._goals[-9:], GoalStatus(goal_info=info, status=GoalStatus.STATUS_EXECUTING)]
        self._publish()
        self._forward.publish(goal)

    def _on_status(self, status: EpisodeStatus) -> None:
        self._last = status
        current = self._goals[-1] if self._goals else None
        if current is None or current.status != GoalStatus.STATUS_EXECUTING:
            return
        over = (status.motions >= self._motions_at_goal and status.motion == EpisodeStatus.MOTION_IDLE
                and status.last_outcome != EpisodeStatus.OUTCOME_NONE)
        if over:
            reached = status.last_outcome == EpisodeStatus.OUTCOME_REACHED
            current.status = GoalStatus.STATUS_SUCCEEDED if reached else GoalStatus.STATUS_ABORTED
            self._publish()

    def _publish(self) -> None:
        self._status.publish(GoalStatusArray(status_list=self._goals))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--sim-goal', default='sim/goal_pose')
    parser.add_argument('--sim-status', default='sim/episode_status')
    args = parser.parse_args()
    rclpy.init()
    standin = Nav2StandIn(sim_goal=args.sim_goal, sim_status=args.sim_status)
    print('nav2 stand-in ready', flush=True)
    try:
        rclpy.spin(standin.node)
    except KeyboardInterrupt:
        pass
    finally:
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
