"""Nav2 monitor node: the episode status a real robot's policy waits on, in place of the simulated bridge's.

Follows the policy's goals (``goal_pose``, which Nav2's navigator takes), Nav2's
``navigate_to_pose/_action/status`` (action_msgs/GoalStatusArray), the base's odometry and
the mapping node's ``map_updated``, and publishes ``episode_status`` whenever it changes: a
motion is over when Nav2 reports its goal (the first goal the action status lists that it did not
list when the goal was sent) succeeded, aborted or canceled and the mapping has
integrated the frames up to the last odometry (or ``settle_timeout`` passed), or when the robot
made no progress for ``stuck_timeout`` seconds; the budget counts the mapping's keyframes. The status
is stamped with the newest odometry's stamp (zero before any), the sensors' clock.
It does not cancel Nav2's goal when the budget is spent: the base finishes its last motion.
A goal Nav2 cannot follow ends its motion as rejected (an error line); odometry it cannot use,
map updates of another episode or of fewer keyframes, and Nav2 status codes action_msgs does
not define are logged (one error line each) and not taken.
"""

from __future__ import annotations

import sys
import time

import numpy as np
from action_msgs.msg import GoalStatusArray
from asr_msgs.msg import EpisodeStatus, MapUpdated
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Header

from asr_common import node_runtime
from asr_common.node_params import Param, declare
from asr_common.ros_convert import stamp_ns, time_of_ns
from asr_robot.nav_monitor import (
    GOAL_CODES,
    MonitorConfig,
    NavMonitor,
    goal_problem,
    position_problem,
    unknown_codes,
)

PARAMS = {
    'goal_topic': Param('goal_pose', "the policy's goals, which Nav2's bt_navigator takes"),
    'nav_status_topic': Param('navigate_to_pose/_action/status', "Nav2's NavigateToPose action status"),
    'odom_topic': Param('odom', 'odometry of the base'),
    'updated_topic': Param('map_updated', "the mapping node's frame count (keyframes)"),
    'status_topic': Param('episode_status', 'the episode status the policy waits on'),
    'episode_id': Param('robot', 'episode name in the status and the records'),
    'frame_budget': Param(200, 'keyframes the episode may take'),
    'stuck_timeout': Param(20.0, 'seconds without progress after which a motion is over (blocked)'),
    'stuck_distance': Param(0.1, 'metres the base must move to count as progress'),
    'settle_timeout': Param(2.0, 'seconds an ended goal waits for a map update of the frames taken where the base '
                                 'stopped before its motion is over (0: over at Nav2\'s word)'),
    'map_frame': Param('map', 'frame of the status header'),
}


class NavMonitorNode(Node):
    """Feeds the monitor core and publishes its status on every change."""

    def __init__(self) -> None:
        super().__init__('nav_monitor')
        self.p = p = declare(self, PARAMS)
        self.core = NavMonitor(MonitorConfig(episode_id=p['episode_id'], frame_budget=p['frame_budget'],
                                             stuck_timeout_s=p['stuck_timeout'], stuck_distance=p['stuck_distance'],
                                             settle_timeout_s=p['settle_timeout']))
        deep = node_runtime.reliable_latched(100)
        # rcl_action's status QoS: reliable, transient local, the last array
        action_status = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                   durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.create_subscription(PoseStamped, p['goal_topic'], self._on_goal, deep)
        self.create_subscription(GoalStatusArray, p['nav_status_topic'], self._on_nav_status, action_status)
        self.create_subscription(Odometry, p['odom_topic'], self._on_odom,
                                 QoSProfile(depth=50, reliability=ReliabilityPolicy.BEST_EFFORT))
        self.create_subscription(MapUpdated, p['updated_topic'], self._on_updated, node_runtime.reliable_latched(10))
        self._status = self.create_publisher(EpisodeStatus, p['status_topic'], deep)
        self.create_timer(0.2, lambda: self._publish(self.core.tick(now_s=time.monotonic())))
        self._publish(f"Episode '{p['episode_id']}': a budget of {p['frame_budget']} keyframes; waiting for a goal")

    def _on_goal(self, goal: PoseStamped) -> None:
        p, q = goal.pose.position, goal.pose.orientation
        problem = goal_problem([p.x, p.y, p.z], [q.x, q.y, q.z, q.w])
        self._publish(self.core.on_goal(now_s=time.monotonic(), problem=problem), error=problem is not None)

    def _on_nav_status(self, array: GoalStatusArray) -> None:
        goals = [(bytes(s.goal_info.goal_id.uuid), s.status) for s in array.status_list]
        unknown = unknown_codes(goals)
        if unknown:
            self.get_logger().error(f"Nav2's status holds unknown status codes {unknown[:8]}"
                                    f"{' and more' if len(unknown) > 8 else ''}; their goals are ignored")
        known = [(goal, code) for goal, code in goals if code in GOAL_CODES]
        self._publish(self.core.on_nav_status(known, now_s=time.monotonic()))

    def _on_odom(self, odom: Odometry) -> None:
        p = odom.pose.pose.position
        position = np.array([p.x, p.y, p.z])
        problem = position_problem(position)
        if problem is not None:
            self.get_logger().error(f'Dropped an odometry message: {problem}')
            return
        self._publish(self.core.on_odom(position, now_s=time.monotonic(), stamp_ns=stamp_ns(odom.header)))

    def _on_updated(self, update: MapUpdated) -> None:
        problem = self.core.frames_problem(update.frames_integrated, update.episode_id)
        if problem is not None:
            self.get_logger().error(f'Dropped a map update: {problem}')
            return
        self._publish(self.core.on_frames(update.frames_integrated, stamp_ns=stamp_ns(update.header)))

    def _publish(self, line: str | None, *, error: bool = False) -> None:
        if line is None:
            return
        if error:  # rclpy wants one severity per call site
            self.get_logger().error(line)
        else:
            self.get_logger().info(line)
        # the sensors' clock, as the bridge stamps its status with its frames': the mapping places episode
        # boundaries by comparing this stamp with its frames', and a node's own clock may be another one
        header = Header(stamp=time_of_ns(self.core.odom_stamp_ns), frame_id=self.p['map_frame'])
        self._status.publish(self.core.status(header))

    def on_stop(self, _executor) -> None:
        node_runtime.flush([self._status])


def main(args: list[str] | None = None) -> int:
    return node_runtime.run_node(args, executable='nav_monitor', summary=__doc__.strip(), params=PARAMS,
                                 factory=NavMonitorNode)


if __name__ == '__main__':
    sys.exit(main())
