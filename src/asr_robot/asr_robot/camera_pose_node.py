"""Camera pose node: the optical-frame ``camera_pose`` the mapping takes, from a real robot's base pose.

Subscribes to the base's odometry (nav_msgs/Odometry, odom -> base_link) or, with
``source: pose``, to a PoseStamped of the base from a SLAM system, composes it with the
fixed mount base_link -> rgb_camera_link (the Azure Kinect driver's optical frame; its
calibration is on /tf_static) and publishes the camera's pose with the input's stamp.
A message with a non-finite position, one farther than 1000 km from the origin (no odometry or
map a robot explores spans that) or a degenerate orientation is logged and dropped.
"""

from __future__ import annotations

import sys

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from asr_common import node_runtime
from asr_common.camera_mount import FORWARD_OPTICAL_XYZW, camera_in_map, mount_from
from asr_common.errors import ConfigError
from asr_common.geometry import position_problem
from asr_common.node_params import Param, declare
from asr_common.ros_convert import pose_from_msg, pose_msg

PARAMS = {
    'source': Param('odom', "what gives the base's pose: odom (nav_msgs/Odometry) or pose (geometry_msgs/PoseStamped)"),
    'odom_topic': Param('odom', 'odometry of the base (odom -> base_link)'),
    'base_pose_topic': Param('base_pose', "the base's pose from a SLAM system (source: pose)"),
    'camera_pose_topic': Param('camera_pose', "the camera's optical-frame pose, what the mapping node takes"),
    'mount_xyz': Param([0.0, 0.0, 1.2], 'base_link -> camera optical frame translation, metres'),
    'mount_quaternion': Param(list(FORWARD_OPTICAL_XYZW),
                              'base_link -> camera optical frame rotation [x, y, z, w] (default: looking along x)'),
    'input_qos': Param('reliable', "subscription of the base pose: reliable (a base driver's default; a lost "
                       'pose drops its frame) or best_effort (for a sensor-data publisher)'),
    'map_frame': Param('map', 'frame of the published pose (the odometry frame, or the SLAM map)'),
}


class CameraPoseNode(Node):
    """Publishes base pose * mount for every base pose that arrives."""

    def __init__(self) -> None:
        super().__init__('camera_pose')
        self.p = p = declare(self, PARAMS)
        self._mount = mount_from(xyz=p['mount_xyz'], quaternion_xyzw=p['mount_quaternion'])
        if p['source'] not in ('odom', 'pose'):
            raise ConfigError(f"source '{p['source']}' is not odom or pose.")
        if p['input_qos'] not in ('reliable', 'best_effort'):
            raise ConfigError(f"input_qos '{p['input_qos']}' is not reliable or best_effort.")
        inputs = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE if p['input_qos'] == 'reliable'
                            else ReliabilityPolicy.BEST_EFFORT)
        if p['source'] == 'odom':
            self.create_subscription(Odometry, p['odom_topic'], lambda m: self._on_base(m.header, m.pose.pose), inputs)
        else:
            self.create_subscription(PoseStamped, p['base_pose_topic'], lambda m: self._on_base(m.header, m.pose),
                                     inputs)
        self._publisher = self.create_publisher(PoseStamped, p['camera_pose_topic'], node_runtime.reliable_latched(100))
        topic = p['odom_topic'] if p['source'] == 'odom' else p['base_pose_topic']
        self.get_logger().info(f"Camera pose from '{topic}' and the mount {p['mount_xyz']} {p['mount_quaternion']}")

    def _on_base(self, header, pose) -> None:
        try:
            base = pose_from_msg(pose)
        except ValueError as exc:
            self.get_logger().error(f'Dropped a base pose: {exc}')
            return
        problem = position_problem(base.position)
        if problem is not None:
            self.get_logger().error(f'Dropped a base pose: {problem}')
            return
        out = PoseStamped()
        out.header.stamp, out.header.frame_id = header.stamp, self.p['map_frame']
        out.pose = pose_msg(camera_in_map(base, self._mount))
        self._publisher.publish(out)


def main(args: list[str] | None = None) -> int:
    return node_runtime.run_node(args, executable='camera_pose', summary=__doc__.strip(), params=PARAMS,
                                 factory=CameraPoseNode)


if __name__ == '__main__':
    sys.exit(main())
