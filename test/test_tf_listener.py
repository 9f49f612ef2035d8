"""The TF listener over DDS: latched static transforms reach a late listener, /tf samples are interpolated,
and a malformed transform is dropped while the rest of its message is kept."""

from __future__ import annotations

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import TransformStamped
from rclpy.executors import SingleThreadedExecutor
from tf2_msgs.msg import TFMessage

from asr_common.tf_buffer import ConnectivityError
from asr_common.tf_listener import TF_QOS, TF_STATIC_QOS, TfListener

S = 10**9


def edge(parent: str, child: str, *, seconds: float, xyz, xyzw=(0.0, 0.0, 0.0, 1.0)) -> TransformStamped:
    msg = TransformStamped()
    msg.header.frame_id, msg.child_frame_id = parent, child
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(seconds * S), S)
    msg.transform.translation.x, msg.transform.translation.y, msg.transform.translation.z = xyz
    r = msg.transform.rotation
    r.x, r.y, r.z, r.w = xyzw
    return msg


@pytest.fixture
def nodes():
    rclpy.init()
    broadcaster, listener = rclpy.create_node('tf_broadcaster_test'), rclpy.create_node('tf_listener_test')
    executor = SingleThreadedExecutor()
    executor.add_node(broadcaster)
    executor.add_node(listener)
    yield broadcaster, listener, executor
    executor.shutdown()
    broadcaster.destroy_node()
    listener.destroy_node()
    rclpy.try_shutdown()


def spin_until(executor, predicate, *, what: str, timeout_s: float = 30.0) -> None:
    spun = 0
    while not predicate():
        assert spun < timeout_s / 0.05, f'timed out waiting for {what}'
        executor.spin_once(timeout_sec=0.05)
        spun += 1


def test_a_late_listener_gets_the_latched_mount_and_interpolates_the_odometry(nodes) -> None:
    broadcaster, listener, executor = nodes
    static = broadcaster.create_publisher(TFMessage, '/tf_static', TF_STATIC_QOS)
    static.publish(TFMessage(transforms=[
        edge('base_link', 'camera_base', seconds=0, xyz=(0.1, 0.0, 1.1)),
        edge('camera_base', 'rgb_camera_link', seconds=0, xyz=(0.0, 0.03, 0.0), xyzw=(-0.5, 0.5, -0.5, 0.5)),
        edge('/odom', 'base_link', seconds=0, xyz=(np.nan, 0.0, 0.0)),  # malformed: dropped, the others kept
    ]))
    tf = TfListener(listener)  # after the static transforms went out: transient local brings them
    spin_until(executor, lambda: 'rgb_camera_link' in tf.buffer.frames(), what='the latched static transforms')
    mount = tf.buffer.lookup(target='base_link', source='rgb_camera_link')
    np.testing.assert_allclose(mount.translation, [0.1, 0.03, 1.1], atol=1e-12)
    with pytest.raises(ConnectivityError):
        tf.buffer.lookup(target='odom', source='base_link')

    dynamic = broadcaster.create_publisher(TFMessage, '/tf', TF_QOS)
    spin_until(executor, lambda: dynamic.get_subscription_count() > 0, what='the /tf subscription')
    for second in (1.0, 2.0):  # floats: an int in a float64 field goes out as 0
        dynamic.publish(TFMessage(transforms=[edge('odom', 'base_link', seconds=second, xyz=(second, 0.0, 0.0))]))
    spin_until(executor, lambda: tf.buffer.newest_stamp(parent='odom', child='base_link') == 2 * S,
               what='the odometry transforms')
    camera = tf.buffer.lookup(target='odom', source='rgb_camera_link', stamp=int(1.5 * S))
    np.testing.assert_allclose(camera.translation, [1.6, 0.03, 1.1], atol=1e-12)
