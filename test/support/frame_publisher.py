"""A test-side node that publishes the parts of RGB-D frames in a chosen order, one part per timer tick."""

from __future__ import annotations

import numpy as np
from asr_msgs.msg import MapUpdated
from geometry_msgs.msg import PoseStamped
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from ros_watch import Watcher
from sensor_msgs.msg import CameraInfo, Image

LATCHED = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
SIZE = 16


class FramePublisher(Watcher):
    """Publishes the parts of a frame in a given order, one per timer tick."""

    def __init__(self) -> None:
        super().__init__('race_test')
        self.updates: list[MapUpdated] = []
        self.node.create_subscription(MapUpdated, 'map_updated', self.updates.append, LATCHED)
        self.publishers = {'colour': self.node.create_publisher(Image, 'rgb/image_raw', LATCHED),
                           'depth': self.node.create_publisher(Image, 'depth_to_rgb/image_raw', LATCHED),
                           'info': self.node.create_publisher(CameraInfo, 'rgb/camera_info', LATCHED),
                           'pose': self.node.create_publisher(PoseStamped, 'camera_pose', LATCHED)}
        self._queue: list[tuple[str, object]] = []
        self.node.create_timer(0.03, self._publish_next)

    def _publish_next(self) -> None:
        if self._queue:
            part, msg = self._queue.pop(0)
            self.publishers[part].publish(msg)

    def wait_for_mapping(self) -> None:
        self.spin_until(lambda: min(p.get_subscription_count() for p in self.publishers.values()) > 0, timeout=60)

    def send(self, sec: int, order: tuple[str, ...]) -> None:
        messages = frame_parts(sec)
        self._queue = [(part, messages[part]) for part in order]
        self.spin_until(lambda: not self._queue, timeout=30)

    def frames(self) -> int:
        return self.updates[-1].frames_integrated if self.updates else 0


def frame_parts(sec: int) -> dict:
    """A 16x16 frame 2 m in front of a wall, all four parts stamped ``sec``."""
    info = CameraInfo(width=SIZE, height=SIZE, k=[10.0, 0.0, 7.5, 0.0, 10.0, 7.5, 0.0, 0.0, 1.0])
    colour = Image(encoding='rgb8', width=SIZE, height=SIZE, step=SIZE * 3,
                   data=np.random.default_rng(sec).integers(0, 255, SIZE * SIZE * 3, dtype=np.uint8).tobytes())
    depth = Image(encoding='16UC1', width=SIZE, height=SIZE, step=SIZE * 2,
                  data=np.full(SIZE * SIZE, 2000, '<u2').tobytes())
    pose = PoseStamped()
    pose.pose.orientation.w = 1.0
    pose.pose.position.x = 0.01 * sec
    for msg in (info, colour, depth, pose):
        msg.header.stamp.sec = sec
    return {'colour': colour, 'depth': depth, 'info': info, 'pose': pose}
