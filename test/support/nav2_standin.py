"""A stand-in for Nav2 in tests: a navigate_to_pose action server that moves the simulated robot to the base goal.

Each base goal (NavigateToPose) becomes the camera pose the mount puts at that base pose (1.2 m up,
looking along the base's x, as config/robot.yaml's mount), sent to the bridge's own goal topic. The
goal succeeds when the bridge reports the motion reached, and is aborted when it was blocked,
refused or stopped by the budget; a goal that a newer one preempts is aborted, as Nav2 does, and a
cancel request is granted. Every base goal received is printed, for the test to read.
"""

from __future__ import annotations

import argparse

import rclpy
from asr_msgs.msg import EpisodeStatus
from geometry_msgs.msg import PoseStamped
from nav2_msgs.action import NavigateToPose
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.task import Future

from asr_common.camera_mount import FORWARD_OPTICAL_XYZW, camera_in_map, mount_from
from asr_common.ros_convert import pose_from_msg, pose_msg

LATCHED = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
MOUNT = mount_from(xyz=[0.0, 0.0, 1.2], quaternion_xyzw=FORWARD_OPTICAL_XYZW)


class Nav2StandIn:
    def __init__(self, *, sim_goal: str, sim_status: str) -> None:
        self.node = rclpy.create_node('nav2_standin')
        self.node.create_subscription(EpisodeStatus, sim_status, self._on_status, LATCHED)
        self._forward = self.node.create_publisher(PoseStamped, sim_goal, LATCHED)
        self._server = ActionServer(self.node, NavigateToPose, 'navigate_to_pose', execute_callback=self._execute,
                                    goal_callback=lambda _goal: GoalResponse.ACCEPT,
                                    handle_accepted_callback=self._accepted,
                                    cancel_callback=lambda _handle: CancelResponse.ACCEPT)
        self._current = None
        self._last: EpisodeStatus | None = None
        self._changed = Future()

    def _accepted(self, handle) -> None:
        self._current = handle  # the goal it preempts sees it is no longer current and is aborted
        self._wake()
        handle.execute()

    def _on_status(self, status: EpisodeStatus) -> None:
        self._last = status
        self._wake()

    def _wake(self) -> None:
        self._changed.set_result(None)
        self._changed = Future()

    async def _execute(self, handle) -> NavigateToPose.Result:
        base = handle.request.pose
        p, q = base.pose.position, base.pose.orientation
        print(f'base goal {p.x:.6f} {p.y:.6f} {p.z:.6f} {q.x:.6f} {q.y:.6f} {q.z:.6f} {q.w:.6f}', flush=True)
        motions_at_goal = (self._last.motions if self._last else 0) + 1
        camera = PoseStamped(header=base.header)
        camera.pose = pose_msg(camera_in_map(pose_from_msg(base.pose), MOUNT))
        self._forward.publish(camera)
        while True:
            await self._changed
            if handle is not self._current:
                handle.abort()
                return NavigateToPose.Result(error_msg='preempted by a newer goal')
            if handle.is_cancel_requested:
                handle.canceled()
                return NavigateToPose.Result()
            status = self._last
            if (status is not None and status.motions >= motions_at_goal and status.motion == EpisodeStatus.MOTION_IDLE
                    and status.last_outcome != EpisodeStatus.OUTCOME_NONE):
                break
            handle.publish_feedback(NavigateToPose.Feedback())
        if status.last_outcome == EpisodeStatus.OUTCOME_REACHED:
            handle.succeed()
            return NavigateToPose.Result()
        handle.abort()
        return NavigateToPose.Result(error_code=104, error_msg=status.message[:200])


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
