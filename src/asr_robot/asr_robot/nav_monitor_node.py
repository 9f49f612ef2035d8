"""Nav2 monitor node: sends the policy's goals to Nav2 as base goals and publishes the episode status.

The policy chooses camera viewpoints (``goal``); the base goal is the yaw-only pose on the floor that
puts the camera there through the mount (``base_link -> camera_frame`` from /tf_static, else
mount_xyz and mount_quaternion), in the goal's frame, published on ``base_goal`` and sent through
Nav2's ``navigate_to_pose`` action (``goal_interface: action``; a superseded goal is canceled) or
published on ``goal_pose`` for bt_navigator (``goal_interface: goal_pose``). It follows what Nav2
says of the goal (the action's answer, feedback and result; on goal_pose the action status), the
base's odometry and the mapping node's ``map_updated``, and publishes ``episode_status`` whenever it
changes: a motion is over when its own goal succeeded, was rejected, aborted or canceled and the
mapping has integrated the frames up to the last odometry (or ``settle_timeout`` passed), or when the
robot made no progress for ``stuck_timeout`` seconds; the budget counts the mapping's keyframes. The
status is stamped with the newest odometry's stamp (zero before any), the sensors' clock.
It does not cancel Nav2's goal when the budget is spent: the base finishes its last motion.
A goal Nav2 cannot follow (or sent while its action server is missing) ends its motion as rejected
(an error line); odometry it cannot use, map updates of another episode or of fewer keyframes, and
Nav2 status codes action_msgs does not define are logged (one error line each) and not taken.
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
from asr_common.camera_mount import FORWARD_OPTICAL_XYZW, base_goal, mount_from
from asr_common.errors import ConfigError
from asr_common.node_params import Param, declare
from asr_common.ros_convert import ns_of_time, pose_from_msg, pose_msg, stamp_ns, time_of_ns
from asr_common.tf_listener import TfListener
from asr_robot.nav2_goals import GoalEvents, Nav2Goals
from asr_robot.nav_monitor import (
    GOAL_CODES,
    MonitorConfig,
    NavMonitor,
    goal_problem,
    position_problem,
    unknown_codes,
)
from asr_robot.robot_frames import RobotFrames, mount_of

FEEDBACK_PERIOD_S = 1.0  # the status carries Nav2's feedback at most this often

PARAMS = {
    'goal_topic': Param('goal', "the policy's goals: the camera poses it chose"),
    'goal_interface': Param('action', "how goals go to Nav2: action (navigate_to_pose) or goal_pose (bt_navigator's "
                                      'topic, where Nav2 runs without its action reachable)'),
    'navigate_action': Param('navigate_to_pose', "Nav2's NavigateToPose action"),
    'behavior_tree': Param('', "the behaviour tree Nav2 navigates with (empty: Nav2's default)"),
    'goal_pose_topic': Param('goal_pose', 'where base goals go with goal_interface goal_pose'),
    'base_goal_topic': Param('base_goal', 'every base goal sent, for the bag'),
    'nav_status_topic': Param('navigate_to_pose/_action/status', "Nav2's NavigateToPose action status (goal_pose)"),
    'odom_topic': Param('odom', 'odometry of the base'),
    'updated_topic': Param('map_updated', "the mapping node's frame count (keyframes)"),
    'status_topic': Param('episode_status', 'the episode status the policy waits on'),
    'episode_id': Param('robot', 'episode name in the status and the records'),
    'frame_budget': Param(200, 'keyframes the episode may take'),
    'stuck_timeout': Param(20.0, 'seconds without progress after which a motion is over (blocked)'),
    'stuck_distance': Param(0.1, 'metres the base must move to count as progress'),
    'settle_timeout': Param(2.0, 'seconds an ended goal waits for the odometry to show the base standing and for '
                                 'the mapping node to take in a frame from there (0: over at Nav2\'s word)'),
    'rest_speed': Param(0.02, "m/s of the odometry's twist under which the base stands (and its pose within 5 mm "
                              'of the message before)'),
    'rest_turn_rate': Param(0.05, "rad/s of the odometry's twist under which the base stands (and its yaw within "
                                  '0.005 rad)'),
    'map_frame': Param('map', 'frame of the status header, and of goals that name none'),
    'base_frame': Param('base_link', "the base's frame"),
    'camera_frame': Param('rgb_camera_link', "the camera's optical frame"),
    'mount_xyz': Param([0.0, 0.0, 1.2], 'base_link -> camera optical frame translation, metres, where TF has none'),
    'mount_quaternion': Param(list(FORWARD_OPTICAL_XYZW), 'base_link -> camera optical frame rotation [x, y, z, w] '
                              'where TF has none (default: looking along x)'),
}


class NavMonitorNode(Node):
    """Feeds the monitor core and publishes its status on every change."""

    def __init__(self) -> None:
        super().__init__('nav_monitor')
        self.p = p = declare(self, PARAMS)
        self.core = NavMonitor(MonitorConfig(episode_id=p['episode_id'], frame_budget=p['frame_budget'],
                                             stuck_timeout_s=p['stuck_timeout'], stuck_distance=p['stuck_distance'],
                                             settle_timeout_s=p['settle_timeout'], rest_speed=p['rest_speed'],
                                             rest_turn_rate=p['rest_turn_rate']))
        deep = node_runtime.reliable_latched(100)
        if p['goal_interface'] not in ('action', 'goal_pose'):
            raise ConfigError(f"goal_interface '{p['goal_interface']}' is not action or goal_pose.")
        self._frames = RobotFrames(world=p['map_frame'], base=p['base_frame'], camera=p['camera_frame'])
        self._mount = mount_from(xyz=p['mount_xyz'], quaternion_xyzw=p['mount_quaternion'])
        self._tf = TfListener(self)
        self._nav2, self._feedback_sent_s = None, -FEEDBACK_PERIOD_S
        if p['goal_interface'] == 'action':
            events = GoalEvents(response=self._on_response, feedback=self._on_feedback, result=self._on_result)
            self._nav2 = Nav2Goals(self, action=p['navigate_action'], behavior_tree=p['behavior_tree'], events=events)
        else:  # rcl_action's status QoS: reliable, transient local, the last array
            action_status = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                       durability=DurabilityPolicy.TRANSIENT_LOCAL)
            self.create_subscription(GoalStatusArray, p['nav_status_topic'], self._on_nav_status, action_status)
            self._goal_pose = self.create_publisher(PoseStamped, p['goal_pose_topic'], deep)
        self._base_goal = self.create_publisher(PoseStamped, p['base_goal_topic'], deep)
        self.create_subscription(PoseStamped, p['goal_topic'], self._on_goal, deep)
        self.create_subscription(Odometry, p['odom_topic'], self._on_odom,
                                 QoSProfile(depth=50, reliability=ReliabilityPolicy.BEST_EFFORT))
        self.create_subscription(MapUpdated, p['updated_topic'], self._on_updated, node_runtime.reliable_latched(10))
        self._status = self.create_publisher(EpisodeStatus, p['status_topic'], deep)
        self.create_timer(0.2, lambda: self._publish(self.core.tick(now_s=time.monotonic())))
        self._publish(f"Episode '{p['episode_id']}': a budget of {p['frame_budget']} keyframes; goals to Nav2 by "
                      f"{p['goal_interface']}; waiting for a goal")

    def _on_goal(self, goal: PoseStamped) -> None:
        p, q = goal.pose.position, goal.pose.orientation
        problem = goal_problem([p.x, p.y, p.z], [q.x, q.y, q.z, q.w])
        if problem is None and self._nav2 is not None and not self._nav2.ready():
            problem = f"Nav2's {self.p['navigate_action']} action server is not there"
        if problem is not None:
            self._publish(self.core.on_goal(now_s=time.monotonic(), problem=problem), error=True)
            return
        mount = mount_of(self._tf.buffer, self._frames, fallback=self._mount).mount
        base = PoseStamped()  # stamp zero: Nav2 transforms the goal with the newest transforms
        base.header.frame_id = goal.header.frame_id or self.p['map_frame']
        base.pose = pose_msg(base_goal(pose_from_msg(goal.pose), mount))
        self._base_goal.publish(base)
        if self._nav2 is None:
            self._goal_pose.publish(base)
            self._publish(self.core.on_goal(now_s=time.monotonic()))
        else:
            goal_id = self._nav2.send(base)
            self._publish(self.core.on_goal(now_s=time.monotonic(), goal_id=goal_id))

    def _on_response(self, goal_id: bytes, accepted: bool) -> None:
        self._publish(self.core.on_goal_response(goal_id, accepted=accepted), error=not accepted)

    def _on_feedback(self, goal_id: bytes, distance_remaining: float, recoveries: int) -> None:
        self.core.on_feedback(goal_id, distance_remaining=distance_remaining, recoveries=recoveries)
        now = time.monotonic()
        if now - self._feedback_sent_s >= FEEDBACK_PERIOD_S:  # Nav2's feedback comes at its controller's rate
            self._feedback_sent_s = now
            self._send_status()

    def _on_result(self, goal_id: bytes, code: int, error_code: int, error_msg: str) -> None:
        self._publish(self.core.on_goal_result(goal_id, code, now_s=time.monotonic(), error_code=error_code,
                                               error_msg=error_msg))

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
        q, twist = odom.pose.pose.orientation, odom.twist.twist
        yaw = float(np.arctan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z)))
        self._publish(self.core.on_odom(position, now_s=time.monotonic(), stamp_ns=stamp_ns(odom.header), yaw=yaw,
                                        speed=float(np.hypot(twist.linear.x, twist.linear.y)),
                                        turn_rate=float(twist.angular.z)))

    def _on_updated(self, update: MapUpdated) -> None:
        problem = self.core.frames_problem(update.frames_integrated, update.episode_id)
        if problem is not None:
            self.get_logger().error(f'Dropped a map update: {problem}')
            return
        self._publish(self.core.on_frames(update.frames_integrated, stamp_ns=stamp_ns(update.header),
                                          seen_ns=ns_of_time(update.newest_frame)))

    def _publish(self, line: str | None, *, error: bool = False) -> None:
        if line is None:
            return
        if error:  # rclpy wants one severity per call site
            self.get_logger().error(line)
        else:
            self.get_logger().info(line)
        self._send_status()

    def _send_status(self) -> None:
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
