"""Demo publisher: synthetic Azure-Kinect-style RGB-D frames, camera info, pose and episode status.

It stands in for the simulated bridge in the main job and the recorder benchmark:
it waits for its subscribers, publishes ``frames`` frames at ``rate`` Hz, waits until
every reliable subscriber has acknowledged them and exits.
"""

from __future__ import annotations

import sys

import numpy as np
from asr_msgs.msg import EpisodeStatus
from geometry_msgs.msg import PoseStamped
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header

from asr_common import node_runtime
from asr_common.geometry import pinhole
from asr_common.node_params import Param, declare
from asr_common.ros_convert import camera_info_msg, image_msg, stamp_at
from asr_sim_bridge.synthetic import synthetic_frames

# What the demo publisher publishes, as recorder topic-list entries.
PUBLISHED_TOPICS = [
    'rgb/image_raw sensor_msgs/msg/Image',
    'depth_to_rgb/image_raw sensor_msgs/msg/Image',
    'rgb/camera_info sensor_msgs/msg/CameraInfo',
    'camera_pose geometry_msgs/msg/PoseStamped',
    'episode_status asr_msgs/msg/EpisodeStatus',
    '/clock rosgraph_msgs/msg/Clock',
]

PARAMS = {
    'width': Param(512, 'image width in pixels'),
    'height': Param(512, 'image height in pixels'),
    'rate': Param(30.0, 'frames per second'),
    'frames': Param(90, 'frames to publish before exiting'),
    'wait_for_subscribers': Param(1, 'start once every topic has this many subscribers'),
    'qos_depth': Param(100, 'history depth of each reliable, transient local publisher'),
    'episode_id': Param('demo', 'episode id in the episode status'),
}


class DemoPublisher(Node):
    """Publishes synthetic frames on the Azure Kinect driver's topic names."""

    def __init__(self) -> None:
        super().__init__('demo_publisher')
        p = declare(self, PARAMS)
        width, height = p['width'], p['height']
        self._rate = p['rate']
        self._frames_total = p['frames']
        self._wait_for = p['wait_for_subscribers']
        self._episode = p['episode_id']
        self._intrinsics = pinhole(width=width, height=height, hfov_deg=60.0, vfov_deg=60.0)
        self._frames = synthetic_frames(self._intrinsics, count=8)
        # Reliable and transient local with a deep history: a subscriber that the publisher
        # has matched before it matched the publisher (discovery is not symmetric) still
        # receives the first frames, and one that fell behind can still be served.
        qos = QoSProfile(
            depth=p['qos_depth'],
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        )
        self._rgb_pub = self.create_publisher(Image, 'rgb/image_raw', qos)
        self._depth_pub = self.create_publisher(Image, 'depth_to_rgb/image_raw', qos)
        self._info_pub = self.create_publisher(CameraInfo, 'rgb/camera_info', qos)
        self._pose_pub = self.create_publisher(PoseStamped, 'camera_pose', qos)
        self._status_pub = self.create_publisher(EpisodeStatus, 'episode_status', qos)
        self._clock_pub = self.create_publisher(Clock, '/clock', qos)
        self._publishers = [
            self._rgb_pub, self._depth_pub, self._info_pub, self._pose_pub, self._status_pub, self._clock_pub,
        ]
        self.sent = 0
        self.done = False
        self._timer = self.create_timer(1.0 / self._rate, self._on_timer)
        self.get_logger().info(
            f'Waiting for {self._wait_for} subscriber(s), then {self._frames_total} frames '
            f'{width}x{height} at {self._rate:g} Hz'
        )

    def _on_timer(self) -> None:
        if self.sent == 0 and min(p.get_subscription_count() for p in self._publishers) < self._wait_for:
            return
        if self.sent >= self._frames_total:
            self._finish()
            return
        self._publish_frame(self.sent)
        self.sent += 1

    def _publish_frame(self, index: int) -> None:
        stamp = stamp_at(index / self._rate)
        header = {'stamp': stamp, 'frame_id': 'rgb_camera_link'}
        frame = self._frames[index % len(self._frames)]
        depth_mm = np.round(frame.depth * 1000.0).astype(np.uint16)
        self._clock_pub.publish(Clock(clock=stamp))
        self._rgb_pub.publish(image_msg(frame.rgb, 'rgb8', Header(**header)))
        self._depth_pub.publish(image_msg(depth_mm, '16UC1', Header(**header)))
        self._info_pub.publish(camera_info_msg(self._intrinsics, Header(**header)))
        pose = PoseStamped(header=Header(stamp=stamp, frame_id='map'))
        pose.pose.position.x = 0.01 * index
        pose.pose.orientation.w = 1.0
        self._pose_pub.publish(pose)
        self._status_pub.publish(
            EpisodeStatus(
                header=pose.header, episode_id=self._episode, scene='synthetic_plane',
                frames_used=index + 1, frame_budget=self._frames_total, path_length=0.01 * index,
                done=index + 1 == self._frames_total,
                done_reason=EpisodeStatus.REASON_BUDGET if index + 1 == self._frames_total else 0,
            )
        )

    def finished(self) -> bool:
        return self.done

    def _finish(self) -> None:
        self._timer.cancel()
        acked = all(p.wait_for_all_acked(Duration(seconds=10.0)) for p in self._publishers)
        outcome = 'every subscriber acknowledged them' if acked else 'not every subscriber acknowledged them'
        self.get_logger().info(f'Published {self.sent} frames; {outcome}')
        self.done = True


def main(args: list[str] | None = None) -> int:
    return node_runtime.run_node(args, executable='demo_publisher', summary=__doc__.strip(), params=PARAMS,
                                 factory=DemoPublisher)


if __name__ == '__main__':
    sys.exit(main())
