"""Robot twin: what an Azure Kinect driver and a Nav2 base publish, from the simulator, and nothing more.

Publishes the driver's rgb/image_raw (bgra8) and depth_to_rgb/image_raw (16UC1) with their
camera_info, unrectified through a rational_polynomial lens whose coefficients camera_info
carries, depth stamped a few ms after colour; /tf_static base_link -> camera_base ->
depth_camera_link -> rgb_camera_link; /tf map -> odom (drifting, as a localisation corrects
odometry) and odom -> base_link, with odom, at the odometry's own rate; Nav2's plan; and, for
tests and evaluation only, ground_truth/camera_pose. Serves Nav2's navigate_to_pose: it plans
on the free floor, drives the simulated base, gives feedback, aborts a preempted goal as Nav2
does and fails a goal it cannot reach with Nav2's error codes.
"""

from __future__ import annotations

import sys
import time
from collections import deque

from geometry_msgs.msg import PoseStamped
from nav2_msgs.action import NavigateToPose
from nav_msgs.msg import Odometry, Path
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.task import Future
from sensor_msgs.msg import CameraInfo, Image, PointCloud2
from tf2_msgs.msg import TFMessage

from asr_common import node_runtime
from asr_common.node_params import declare
from asr_common.ros_convert import pose_from_msg
from asr_common.tf_listener import TF_QOS, TF_STATIC_QOS
from asr_common.threads import limit_threads, resolve
from asr_sim_bridge.bridge_core import BridgeCore
from asr_sim_bridge.twin.frames import kinect_chain
from asr_sim_bridge.twin.messages import static_message
from asr_sim_bridge.twin.navigator import NavError
from asr_sim_bridge.twin.params import (
    PARAMS,
    goal_numbers,
    twin_bridge_config,
    twin_drift,
    twin_frames,
    twin_mount,
)
from asr_sim_bridge.twin.twin_core import MotionEnd, TwinCore, TwinFrames, TwinOutput

SENSOR_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)  # the driver's: reliable, volatile
STANDING_PERIOD_S = 0.05  # how often a standing base's clock and odometry move on
REPEAT_PERIOD_S = 1.0  # how often the standing camera's frame goes out again before the first goal
FRAME_OUTPUTS = (('colour', Image), ('colour_info', CameraInfo), ('depth', Image), ('depth_info', CameraInfo),
                 ('points', PointCloud2))


class RobotTwin(Node):
    """Holds the twin core, publishes its outputs and serves its Nav2 goals; the episode lives in twin_core."""

    def __init__(self) -> None:
        super().__init__('robot_twin')
        self.p = p = declare(self, PARAMS)
        limit_threads(resolve(p['threads']))
        mount = twin_mount(p)
        frames = TwinFrames(map_frame=p['map_frame'], odom_frame=p['odom_frame'], base_frame=p['base_frame'])
        bridge = BridgeCore(twin_bridge_config(p, mount), frames=twin_frames(p), episode_id='twin',
                            clock_start=round(time.time(), 3))
        self.core = TwinCore(bridge, mount=mount, drift=twin_drift(p), odom_rate=p['odom_rate'], frames=frames)
        self.outputs = {name: self.create_publisher(kind, p[f'{name}_topic'], SENSOR_QOS)
                        for name, kind in FRAME_OUTPUTS}
        self.outputs['ground_truth'] = self.create_publisher(PoseStamped, p['ground_truth_topic'], SENSOR_QOS)
        self._odom = self.create_publisher(Odometry, p['odom_topic'], SENSOR_QOS)
        self._tf = self.create_publisher(TFMessage, '/tf', TF_QOS)
        self._plan = self.create_publisher(Path, p['plan_topic'], SENSOR_QOS)
        static = self.create_publisher(TFMessage, '/tf_static', TF_STATIC_QOS)
        static.publish(static_message(kinect_chain(mount, base_frame=p['base_frame']), stamp=bridge.stamp()))
        self._faults = {name: goal_numbers(p[f'{name}_goals']) for name in ('reject', 'abort', 'stall')}
        self._goals = 0
        self._current = None
        self._changed = Future()
        self._last = TwinOutput([], [], [], MotionEnd.REACHED, '', [])
        self._late: deque = deque()  # (due, tf, odometry) held back by tf_lag
        self._first_frame_due = True
        self._next_due = self._stood_at = self._repeated_at = time.monotonic()
        ActionServer(self, NavigateToPose, p['navigate_action'], execute_callback=self._execute,
                     goal_callback=self._on_goal, handle_accepted_callback=self._on_accepted,
                     cancel_callback=self._on_cancel)
        # Steps while the base drives (or its first frame waits): cancelled while it stands, when the coarser
        # timer sends the standing base's clock, odometry and late TF, so that a standing twin leaves the CPU
        # to the nodes under test.
        self._timer = self.create_timer(0.002, self._on_tick)
        self.create_timer(0.01, self._on_standing)
        self.get_logger().info(
            f"Twin of '{bridge.scene.name}' (seed {p['seed']}): Azure Kinect 720P through a rational_polynomial lens, "
            f"mount {list(p['mount_xyz'])} tilted {p['mount_tilt']} rad, odometry at {p['odom_rate']} Hz, "
            f"map -> odom {'drifting' if p['drift'] else 'fixed'}")

    def _on_goal(self, _request) -> GoalResponse:
        self._goals += 1
        if self._goals in self._faults['reject']:
            self.get_logger().warning(f'Rejecting goal {self._goals} (reject_goals)')
            return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    def _on_accepted(self, handle) -> None:
        self._current = handle  # the goal it preempts sees it is no longer current and is aborted, as Nav2 does
        self._wake()
        handle.execute()

    def _on_cancel(self, _handle) -> CancelResponse:
        self._wake()  # the goal's loop looks at its cancel request when it next wakes
        return CancelResponse.ACCEPT

    def _wake(self) -> None:
        self._changed.set_result(None)
        self._changed = Future()

    async def _execute(self, handle) -> NavigateToPose.Result:
        number, request = self._goals, handle.request
        if request.pose.header.frame_id not in ('', self.p['map_frame']):
            handle.abort()
            return NavigateToPose.Result(error_code=NavError.GOAL_OUTSIDE_MAP,
                                         error_msg=f"the goal is in '{request.pose.header.frame_id}', not in the map")
        motion = None  # the core's number of this goal's motion; a stalled base makes none
        if number in self._faults['stall']:
            self._publish(self.core.stop())
            self.get_logger().warning(f'Goal {number} accepted, the base stands still (stall_goals)')
        else:
            route = self.core.navigate(pose_from_msg(request.pose.pose))
            if number in self._faults['abort'] and (route.error is not NavError.NONE or not route.waypoints):
                return self._controller_fails(handle)  # nothing to drive: it fails at once
            if route.error is not NavError.NONE:
                self._publish(self.core.stop())
                self.get_logger().warning(f'Goal {number} failed: {route.message}')
                handle.abort()
                return NavigateToPose.Result(error_code=route.error, error_msg=route.message)
            self._plan.publish(self.core.plan(route))
            if not route.waypoints:
                handle.succeed()
                return NavigateToPose.Result()
            motion = self.core.motion
            self._timer.reset()
        started = time.monotonic()
        while True:
            await self._changed
            if handle is not self._current:
                self.get_logger().info(f'Goal {number} preempted by goal {self._goals}')
                handle.abort()
                return NavigateToPose.Result(error_code=NavError.NONE, error_msg='preempted by a newer goal')
            if handle.is_cancel_requested:
                self._publish(self.core.stop())
                self.get_logger().info(f'Goal {number} canceled')
                handle.canceled()
                return NavigateToPose.Result()
            if number in self._faults['abort']:  # after the first step
                return self._controller_fails(handle)
            ended = None if motion is None else self.core.ended(motion)
            if ended is not None:
                break
            handle.publish_feedback(self._feedback(started))
        if ended.end is MotionEnd.REACHED:
            handle.succeed()
            return NavigateToPose.Result()
        handle.abort()
        return NavigateToPose.Result(error_code=NavError.FAILED_TO_MAKE_PROGRESS, error_msg=ended.message[:200])

    def _controller_fails(self, handle) -> NavigateToPose.Result:
        self._publish(self.core.stop())
        handle.abort()
        return NavigateToPose.Result(error_code=NavError.FAILED_TO_MAKE_PROGRESS,
                                     error_msg='the controller failed (abort_goals)')

    def _feedback(self, started: float) -> NavigateToPose.Feedback:
        feedback = NavigateToPose.Feedback()
        if self._last.odometry:
            odom = self._last.odometry[-1]
            feedback.current_pose = PoseStamped(header=odom.header, pose=odom.pose.pose)
        elapsed = time.monotonic() - started
        feedback.navigation_time.sec, feedback.navigation_time.nanosec = int(elapsed), int(elapsed % 1 * 1e9)
        feedback.distance_remaining = float(sum(step[1] for step in self.core.bridge.motion.steps))
        return feedback

    def _on_tick(self) -> None:
        self._release_late()
        if time.monotonic() < self._next_due:
            return
        if self._first_frame_due:
            if self._subscribers_ready():
                self._first_frame_due = False
                self._publish(self.core.first_frame())
                self._stood_at = self._repeated_at = time.monotonic()
            return
        output = self.core.tick()
        if output is None:
            self._timer.cancel()  # the base stands: _on_standing takes over until the next goal
            self._stand()
            return
        self._stood_at = time.monotonic()
        if self.p['real_time_factor'] > 0 and output.duration:
            self._next_due = time.monotonic() + output.duration / self.p['real_time_factor']
        self._publish(output)
        self._last = output
        self._wake()

    def _on_standing(self) -> None:
        if self._timer.is_canceled():
            self._release_late()
            self._stand()

    def _stand(self) -> None:
        """Between goals the sim's clock follows the wall's, and the standing base's odometry goes out. Until the
        first goal the camera's frame goes out again now and then, as a streaming driver's would: a volatile
        subscriber that matched just after the first frame went out has nothing else to start on."""
        now = time.monotonic()
        if now - self._stood_at >= STANDING_PERIOD_S:
            rate = self.p['real_time_factor'] or 1.0
            self._publish(self.core.wait((now - self._stood_at) * rate))
            self._stood_at = now
        if self._goals == 0 and now - self._repeated_at >= REPEAT_PERIOD_S:
            self._publish(self.core.again())
            self._repeated_at = now

    def _subscribers_ready(self) -> bool:
        wanted = self.p['wait_for_subscribers']
        counts = [self.outputs[name].get_subscription_count() for name in ('colour', 'colour_info', 'depth')]
        return min(counts + [self._odom.get_subscription_count(), self._tf.get_subscription_count()]) >= wanted

    def _publish(self, output: TwinOutput) -> None:
        node_runtime.write_log(self, output.log)
        if self.p['tf_lag'] > 0:
            self._late.append((time.monotonic() + self.p['tf_lag'], output.tf, output.odometry))
        else:
            self._send_tf(output.tf, output.odometry)
        for frame in output.frames:
            for name, msg in frame.items():
                self.outputs[name].publish(msg)

    def _release_late(self) -> None:
        while self._late and self._late[0][0] <= time.monotonic():
            _, tf, odometry = self._late.popleft()
            self._send_tf(tf, odometry)

    def _send_tf(self, tf: list, odometry: list) -> None:
        if tf:
            self._tf.publish(TFMessage(transforms=tf))
        for msg in odometry:
            self._odom.publish(msg)


def main(args: list[str] | None = None) -> int:
    return node_runtime.run_node(args, executable='robot_twin', summary=__doc__.strip(), params=PARAMS,
                                 factory=RobotTwin)


if __name__ == '__main__':
    sys.exit(main())
