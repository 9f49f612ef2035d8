"""The camera_pose node over DDS: TF, odometry or a localisation's pose in, the camera's optical-frame pose out;
bad poses dropped, frames TF cannot place dropped after a wait."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import pytest
import rclpy
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped, TransformStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import CameraInfo
from tf2_msgs.msg import TFMessage

sys.path.insert(0, str(Path(__file__).resolve().parent / 'support'))
from processes import start, stop, wait_for_text  # noqa: E402
from ros_watch import Watcher  # noqa: E402

from asr_common import node_runtime  # noqa: E402
from asr_common.tf_listener import TF_QOS, TF_STATIC_QOS  # noqa: E402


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
        wait_for_text(node, "The base poses are in 'odom', not the map frame 'map'")
        wait_for_text(node, 'The mount base_link -> rgb_camera_link comes from the YAML (TF does not connect the two): '
                            '[0.200, 0.000, 1.000] m')
    finally:
        assert stop(node) == 0, node.output()
    # REP-105: the odometry's pose is in odom, and so is the camera pose made of it
    assert len(ros.poses) == 1 and ros.poses[0].header.stamp.sec == 3 and ros.poses[0].header.frame_id == 'odom'
    p, q = ros.poses[0].pose.position, ros.poses[0].pose.orientation
    assert (p.x, p.y, p.z) == pytest.approx((1.2, 0.0, 1.0))
    assert (q.x, q.y, q.z, q.w) == pytest.approx((-0.5, 0.5, -0.5, 0.5))  # looking along the base's x


def transform(parent: str, child: str, *, sec: int, x: float = 0.0, y: float = 0.0, z: float = 0.0,
              xyzw=(0.0, 0.0, 0.0, 1.0)) -> TransformStamped:
    msg = TransformStamped()
    msg.header.stamp.sec, msg.header.frame_id, msg.child_frame_id = sec, parent, child
    t, r = msg.transform.translation, msg.transform.rotation
    t.x, t.y, t.z = x, y, z
    r.x, r.y, r.z, r.w = xyzw
    return msg


def test_with_tf_each_frame_gets_the_camera_in_map_at_its_stamp_and_waits_for_late_transforms(
        tmp_path: Path, ros: PoseWatcher) -> None:
    tf = ros.node.create_publisher(TFMessage, '/tf', TF_QOS)
    infos = ros.node.create_publisher(CameraInfo, 'rgb/camera_info', 10)
    node = start(['camera_pose', '--ros-args', '-p', 'source:=tf', '-p', 'tf_wait:=10.0'], log=tmp_path / 'pose.log')
    try:
        wait_for_text(node, 'Camera pose from tf')
        ros.spin_until(lambda: tf.get_subscription_count() > 0 and infos.get_subscription_count() > 0, timeout=30)
        tf.publish(TFMessage(transforms=[transform('map', 'odom', sec=1, y=0.5), transform('map', 'odom', sec=3, y=0.5),
                                         transform('odom', 'base_link', sec=1, x=1.0)]))
        info = CameraInfo()
        info.header.stamp.sec = 2  # newer than the odometry: it waits for the next transform
        infos.publish(info)
        # The driver's latched mount comes after the first frame: the frame waits for it, not on the YAML's.
        static = ros.node.create_publisher(TFMessage, '/tf_static', TF_STATIC_QOS)
        static.publish(TFMessage(transforms=[transform('base_link', 'rgb_camera_link', sec=0, x=0.1, z=1.1,
                                                       xyzw=(-0.5, 0.5, -0.5, 0.5))]))
        tf.publish(TFMessage(transforms=[transform('odom', 'base_link', sec=3, x=3.0)]))
        ros.spin_until(lambda: len(ros.poses) >= 1, timeout=30)
        wait_for_text(node, 'The mount base_link -> rgb_camera_link comes from /tf_static: [0.100, 0.000, 1.100] m')
        info.header.stamp.sec = 9  # no transform ever comes for it
        infos.publish(info)
        wait_for_text(node, "Dropped the frame at 9.000 s: no camera pose ('odom' -> 'base_link' is known from")
    finally:
        assert stop(node) == 0, node.output()
    assert 'comes from the YAML' not in node.output()
    assert len(ros.poses) == 1 and ros.poses[0].header.stamp.sec == 2 and ros.poses[0].header.frame_id == 'map'
    p = ros.poses[0].pose.position
    assert (p.x, p.y, p.z) == pytest.approx((2.1, 0.5, 1.1))  # odometry halfway, map -> odom, the mount from TF


def test_a_localisations_pose_with_covariance_is_a_source(tmp_path: Path, ros: PoseWatcher) -> None:
    poses = ros.node.create_publisher(PoseWithCovarianceStamped, 'amcl_pose', 10)
    node = start(['camera_pose', '--ros-args', '-p', 'source:=pose_cov', '-p', 'base_pose_topic:=amcl_pose'],
                 log=tmp_path / 'pose.log')
    try:
        wait_for_text(node, 'Camera pose from pose_cov')
        ros.spin_until(lambda: poses.get_subscription_count() > 0, timeout=30)
        amcl = PoseWithCovarianceStamped()
        amcl.header.stamp.sec, amcl.header.frame_id = 4, 'map'
        amcl.pose.pose.position.x, amcl.pose.pose.orientation.w = 2.0, 1.0
        poses.publish(amcl)
        ros.spin_until(lambda: len(ros.poses) >= 1, timeout=30)
    finally:
        assert stop(node) == 0, node.output()
    assert ros.poses[0].header.frame_id == 'map' and ros.poses[0].pose.position.x == pytest.approx(2.0)
    assert ros.poses[0].pose.position.z == pytest.approx(1.2)  # the YAML mount: TF has none
