"""The camera_pose node over DDS: base odometry in, the camera's optical-frame pose out; bad poses dropped."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import pytest
import rclpy
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry

sys.path.insert(0, str(Path(__file__).resolve().parent / 'support'))
from processes import start, stop, wait_for_text  # noqa: E402
from ros_watch import Watcher  # noqa: E402

from asr_common import node_runtime  # noqa: E402


class PoseWatcher(Watcher):
    def __init__(self) -> None:
        super().__init__('camera_pose_watcher')
        self.poses: list[PoseStamped] = []
        self.node.create_subscription(PoseStamped, 'camera_pose', self.poses.append, node_runtime.reliable_latched(100))
        self.odom = self.node.create_publisher(Odometry, 'odom', 10)


@pytest.fixture
def ros() -> PoseWatcher:
    rclpy.init()
    watcher = PoseWatcher()
    yield watcher
    watcher.node.destroy_node()
    rclpy.try_shutdown()


def odometry(x: float, *, qw: float = 1.0, sec: int = 1) -> Odometry:
    odom = Odometry()
    odom.header.stamp.sec, odom.header.frame_id, odom.child_frame_id = sec, 'odom', 'base_link'
    odom.pose.pose.position.x, odom.pose.pose.orientation.w = x, qw
    return odom


def test_odometry_becomes_the_camera_pose_and_bad_poses_are_dropped(tmp_path: Path, ros: PoseWatcher) -> None:
    node = start(['camera_pose', '--ros-args', '-p', 'mount_xyz:=[0.2, 0.0, 1.0]'], log=tmp_path / 'pose.log')
    try:
        wait_for_text(node, 'Camera pose from')
        ros.spin_until(lambda: ros.odom.get_subscription_count() > 0, timeout=30)
        ros.odom.publish(odometry(math.nan, sec=1))
        ros.odom.publish(odometry(1.0, qw=0.0, sec=2))  # a zero quaternion
        ros.odom.publish(odometry(1.0, sec=3))
        ros.spin_until(lambda: len(ros.poses) >= 1, timeout=30)
        wait_for_text(node, 'its position is not finite')
        wait_for_text(node, 'orientation is not a valid quaternion')
    finally:
        assert stop(node) == 0, node.output()
    assert len(ros.poses) == 1 and ros.poses[0].header.stamp.sec == 3 and ros.poses[0].header.frame_id == 'map'
    p, q = ros.poses[0].pose.position, ros.poses[0].pose.orientation
    assert (p.x, p.y, p.z) == pytest.approx((1.2, 0.0, 1.0))
    assert (q.x, q.y, q.z, q.w) == pytest.approx((-0.5, 0.5, -0.5, 0.5))  # looking along the base's x
