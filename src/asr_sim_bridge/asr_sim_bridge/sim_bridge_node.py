"""Simulated Azure Kinect and robot: ray-cast RGB-D frames of a scene, driven by goals and paths.

Publishes with the Azure Kinect driver's names and encodings: rgb/image_raw,
depth_to_rgb/image_raw (16UC1 mm or 32FC1 m), their camera_info, an organised
points2 cloud, the camera pose in `map`, odometry, /clock and the episode status.
Takes goal_pose (PoseStamped) and plan (nav_msgs/Path); serves reset_episode and
get_frame_budget. One frame per 0.3 m step, within a 200-frame budget.
"""

from __future__ import annotations

import sys
import time

from asr_msgs.msg import EpisodeStatus
from asr_msgs.srv import GetFrameBudget, ResetEpisode
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry, Path
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image, PointCloud2

from asr_common import node_runtime
from asr_common.node_params import declare
from asr_common.threads import limit_threads, resolve
from asr_sim_bridge.bridge_core import BridgeCore, Output
from asr_sim_bridge.params import PARAMS, bridge_config, frames_config

# What a mapping node needs of a frame: the first waits until each has its subscribers (a volatile
# subscription matched after it would never see it).
FRAME_TOPICS = ('colour', 'colour_info', 'depth')
OUTPUTS = (('colour', Image), ('colour_info', CameraInfo), ('depth', Image), ('depth_info', CameraInfo),
           ('points', PointCloud2), ('pose', PoseStamped), ('odom', Odometry), ('status', EpisodeStatus))


class SimBridge(Node):
    """Publishes what the bridge core renders, a frame per robot step; the episode lives in bridge_core."""

    def __init__(self) -> None:
        super().__init__('sim_bridge')
        self.p = p = declare(self, PARAMS)
        limit_threads(resolve(p['threads']))
        self.core = BridgeCore(bridge_config(p), frames=frames_config(p), episode_id=p['episode_id'])
        sensor = node_runtime.reliable_latched(p['qos_depth'])
        self.outputs = {name: self.create_publisher(kind, p[f'{name}_topic'], sensor) for name, kind in OUTPUTS}
        self.outputs['clock'] = self.create_publisher(Clock, '/clock', sensor)
        self.create_subscription(PoseStamped, p['goal_topic'], lambda m: self._start(
            self.core.start([m.pose], 'goal', frame_id=m.header.frame_id)), 10)
        self.create_subscription(Path, p['path_topic'], lambda m: self._start(
            self.core.start([s.pose for s in m.poses], 'path', frame_id=m.header.frame_id)), 10)
        self.create_service(ResetEpisode, p['reset_service'], self._on_reset)
        self.create_service(GetFrameBudget, p['budget_service'], self._on_budget)
        self._first_frame_due = True
        self._next_due = time.monotonic()
        # Steps while there is a frame to send: cancelled when the robot stands, so that an idle bridge (most
        # of an episode, while the policy decides) leaves the CPU to the mapping; a goal or a reset restarts it.
        self._timer = self.create_timer(0.002, self._on_tick)
        core = self.core
        self.get_logger().info(f"Scene '{core.scene.name}' (seed {p['seed']}), camera {core.camera.model.name}, "
                               f'{core.robot.mode.value} robot, {core.robot.frame_budget}-frame budget'
                               + (f' ({core.robot.reach.describe()})' if p['mode'] == 'ground' else ''))
        self._log_notes()

    def _log_notes(self) -> None:
        """What loading a mesh-file scene repaired or changed."""
        for note in self.core.scene.notes:
            self.get_logger().info(note)

    def on_stop(self, _executor) -> None:
        """Frames still in flight to a slower subscriber (the recorder) are delivered before exit, within the
        flush's 8 s: a subscriber stopped beside it may never acknowledge, and waiting on (30 s, as it did) got
        the bridge killed and the launch failed."""
        if not node_runtime.flush(self.outputs.values()):
            self.get_logger().warning('Not every subscriber acknowledged the last frames before shutdown')

    def _on_reset(self, request: ResetEpisode.Request, response: ResetEpisode.Response) -> ResetEpisode.Response:
        scene = self.core.scene
        refused = self.core.reset(request)
        if refused:
            response.success, response.message = False, refused
            self.get_logger().error(f'Reset refused: {refused}')
            return response
        self._first_frame_due = True
        self._timer.reset()
        response.success, response.message, response.status = True, 'episode reset', self.core.status()
        self.get_logger().info(f"Episode '{self.core.episode_id}' on '{self.core.scene.name}' seed {request.seed}")
        if self.core.scene is not scene:
            self._log_notes()
        return response

    def _on_budget(self, _request, response: GetFrameBudget.Response) -> GetFrameBudget.Response:
        robot = self.core.robot
        response.frames_used, response.frame_budget = robot.frames_used, robot.frame_budget
        response.frames_left = max(robot.budget_left, 0)
        return response

    def _start(self, output: Output) -> None:
        self._publish(output)
        if self.core.moving:
            self._timer.reset()

    def _on_tick(self) -> None:
        if time.monotonic() < self._next_due:
            return
        if self._first_frame_due:
            if self._subscribers_ready():
                self._first_frame_due = False
                self._publish(self.core.frame())
        else:
            output = self.core.tick()
            if output is not None:
                if self.p['real_time_factor'] > 0 and output.duration:
                    self._next_due = time.monotonic() + output.duration / self.p['real_time_factor']
                self._publish(output)
        if not self._first_frame_due and not self.core.moving:
            self._timer.cancel()

    def _subscribers_ready(self) -> bool:
        wanted = {name: self.p['wait_for_subscribers'] for name in FRAME_TOPICS}
        wanted['odom'] = self.p['wait_for_odom_subscribers']
        return all(self.outputs[name].get_subscription_count() >= count for name, count in wanted.items())

    def _publish(self, output: Output) -> None:
        node_runtime.write_log(self, output.log)  # first: whoever reacts to the status finds the reason logged
        for name, msg in output.messages.items():
            self.outputs[name].publish(msg)


def main(args: list[str] | None = None) -> int:
    return node_runtime.run_node(args, executable='sim_bridge', summary=__doc__.strip(), params=PARAMS,
                                 factory=SimBridge)


if __name__ == '__main__':
    sys.exit(main())
