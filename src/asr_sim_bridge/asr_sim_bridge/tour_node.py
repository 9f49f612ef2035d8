"""Scripted tour: sends the bridge a path through every room of a built-in scene and waits for the outcome.

Stands in for the planner in the main job until the closed loop exists. Exits 0 when
the bridge reports the path reached, 1 when it was blocked or rejected.
"""

from __future__ import annotations

import sys

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Header

from asr_msgs.msg import EpisodeStatus
from asr_sim_bridge import node_runtime
from asr_sim_bridge.node_params import Param, declare
from asr_sim_bridge.ros_convert import pose_msg
from asr_sim_bridge.sim.tour import scripted_tour
from asr_sim_bridge.sim.world import load_scene

PARAMS = {
    'scene': Param('apartment', 'built-in scene the bridge simulates'),
    'seed': Param(0, 'its seed'),
    'map_frame': Param('map', 'frame of the path'),
    'path_topic': Param('plan', 'where the bridge takes paths'),
    'status_topic': Param('episode_status', 'where the bridge reports the episode'),
    'wait_for_subscribers': Param(1, 'send the path once the path topic has this many subscribers (bridge, recorder)'),
}


class ScriptedTour(Node):
    """Publishes one tour path once the bridge is up, then reports how it ended."""

    def __init__(self) -> None:
        super().__init__('scripted_tour')
        self.p = p = declare(self, PARAMS)
        scene = load_scene(p['scene'], seed=p['seed'])
        self._poses = scripted_tour(scene)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self._path_pub = self.create_publisher(Path, p['path_topic'], latched)
        status_qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.create_subscription(EpisodeStatus, p['status_topic'], self._on_status, status_qos)
        self._sent = False
        self._bridge_up = False
        self.result: int | None = None
        # Sending waits for both the bridge's first status and enough subscribers, which
        # can come in either order: a timer looks, not only the status callback.
        self._timer = self.create_timer(0.1, self._send_when_ready)
        self.get_logger().info(f"Tour of '{scene.name}' seed {p['seed']}: {len(self._poses)} waypoints")

    def _send_when_ready(self) -> None:
        if not self._sent and self._bridge_up and \
                self._path_pub.get_subscription_count() >= self.p['wait_for_subscribers']:
            self._send()

    def _on_status(self, status: EpisodeStatus) -> None:
        self._bridge_up = True
        if not self._sent:
            self._send_when_ready()
            return
        if status.motions >= 1 and status.motion == EpisodeStatus.MOTION_IDLE and \
                status.last_outcome != EpisodeStatus.OUTCOME_NONE:
            reached = status.last_outcome == EpisodeStatus.OUTCOME_REACHED
            log = self.get_logger().info if reached else self.get_logger().error
            log(f'Tour ended: {status.message}; {status.frames_used} frames, {status.path_length:.2f} m')
            self.result = 0 if reached else 1

    def finished(self) -> bool:
        return self.result is not None

    def exit_code(self) -> int:
        return self.result if self.result is not None else 0

    def _send(self) -> None:
        header = Header(stamp=self.get_clock().now().to_msg(), frame_id=self.p['map_frame'])
        path = Path(header=header, poses=[PoseStamped(header=header, pose=pose_msg(p)) for p in self._poses])
        self._path_pub.publish(path)
        self._sent = True
        self._timer.cancel()
        self.get_logger().info('Tour path sent')


def main(args: list[str] | None = None) -> int:
    return node_runtime.run_node(args, executable='scripted_tour', summary=__doc__.strip(), params=PARAMS,
                                 factory=ScriptedTour)


if __name__ == '__main__':
    sys.exit(main())
