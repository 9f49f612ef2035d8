"""Camera pose node: the optical-frame ``camera_pose`` the mapping takes, from a real robot's TF or base pose.

With ``source: tf`` (REP-105), every camera info's stamp (one per frame the driver takes) gets
the camera's pose in ``map_frame`` at that stamp: map -> base_link interpolated from ``/tf``
(map -> odom from the localisation, odom -> base_link from the odometry) and base_link ->
``camera_frame`` from ``/tf_static`` (the Azure Kinect driver's calibration). A stamp newer than
the transforms waits up to ``tf_wait`` seconds for them, then its frame is dropped with the reason.
With ``source`` odom (nav_msgs/Odometry), pose (geometry_msgs/PoseStamped) or pose_cov
(geometry_msgs/PoseWithCovarianceStamped, as AMCL's ``amcl_pose`` and slam_toolbox's ``pose``),
each base pose is composed with the mount and published in the input's own frame.
The mount comes from /tf_static when TF connects base_frame and camera_frame, else from
mount_xyz and mount_quaternion; with ``source: tf`` the YAML's mount stands in only after the
node's first ``tf_wait`` seconds, so a driver's late /tf_static still places the first frames.
The log says where the mount comes from each time that changes. A base pose with a non-finite
position, one farther than 1000 km from the origin or a degenerate orientation is logged and dropped.
"""

from __future__ import annotations

import sys
import time

from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CameraInfo

from asr_common import names, node_runtime
from asr_common.camera_mount import FORWARD_OPTICAL_XYZW, camera_in_map, mount_from
from asr_common.errors import ConfigError
from asr_common.geometry import Pose, position_problem
from asr_common.node_params import Param, declare
from asr_common.ros_convert import pose_from_msg, pose_msg, stamp_ns, time_of_ns
from asr_common.tf_buffer import TransformError
from asr_common.tf_listener import TfListener
from asr_robot.robot_frames import MountSource, RobotFrames, camera_at, mount_of

SOURCES = {'odom': Odometry, 'pose': PoseStamped, 'pose_cov': PoseWithCovarianceStamped}
PARAMS = {
    'source': Param('odom', "what gives the camera's pose: tf (map -> base_link -> camera at each frame's stamp), "
                    'odom (nav_msgs/Odometry), pose (PoseStamped) or pose_cov (PoseWithCovarianceStamped)'),
    'frame_topic': Param(names.COLOUR_INFO, "the camera info whose stamps are the frames' (source: tf)"),
    'odom_topic': Param('odom', 'odometry of the base (source: odom)'),
    'base_pose_topic': Param('base_pose', "the base's pose from a localisation (source: pose or pose_cov)"),
    'camera_pose_topic': Param(names.CAMERA_POSE, "the camera's optical-frame pose, what the mapping node takes"),
    'map_frame': Param(names.MAP_FRAME, 'the world frame of the poses (source: tf; the others keep their input\'s)'),
    'base_frame': Param('base_link', "the base's frame"),
    'camera_frame': Param('rgb_camera_link', "the camera's optical frame (the Azure Kinect driver's colour camera)"),
    'tf_wait': Param(0.5, "seconds a frame's stamp waits for its transforms before the frame is dropped (source: tf)"),
    'mount_xyz': Param([0.0, 0.0, 1.2], 'base_link -> camera optical frame translation, metres, where TF has none'),
    'mount_quaternion': Param(list(FORWARD_OPTICAL_XYZW), 'base_link -> camera optical frame rotation [x, y, z, w] '
                              'where TF has none (default: looking along x)'),
    'input_qos': Param('reliable', 'subscription of the base pose or camera info: reliable (a driver\'s default) or '
                       'best_effort (for a sensor-data publisher)'),
}


class CameraPoseNode(Node):
    """Publishes the camera's pose for every frame stamp (tf) or base pose (the others) that arrives."""

    def __init__(self) -> None:
        super().__init__('camera_pose')
        self.p = p = declare(self, PARAMS)
        self._yaml_mount = mount_from(xyz=p['mount_xyz'], quaternion_xyzw=p['mount_quaternion'])
        if p['source'] not in ('tf', *SOURCES):
            raise ConfigError(f"source '{p['source']}' is not tf, odom, pose or pose_cov.")
        if p['input_qos'] not in ('reliable', 'best_effort'):
            raise ConfigError(f"input_qos '{p['input_qos']}' is not reliable or best_effort.")
        inputs = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE if p['input_qos'] == 'reliable'
                            else ReliabilityPolicy.BEST_EFFORT)
        self._frames = RobotFrames(world=p['map_frame'], base=p['base_frame'], camera=p['camera_frame'])
        self._tf = TfListener(self)
        self._waiting: dict[int, int] = {}  # frame stamps waiting for their transforms: when each came
        self._started = time.monotonic_ns()
        self._mount_from_tf: bool | None = None  # what the last log line said
        self._warned_frame = False
        if p['source'] == 'tf':
            self.create_subscription(CameraInfo, p['frame_topic'], self._on_frame, inputs)
            self.create_timer(0.02, self._retry)
            topic = p['frame_topic']
        else:
            topic = p['odom_topic'] if p['source'] == 'odom' else p['base_pose_topic']
            self.create_subscription(SOURCES[p['source']], topic, self._on_base, inputs)
        self._publisher = self.create_publisher(PoseStamped, p['camera_pose_topic'], node_runtime.reliable_latched(100))
        self.get_logger().info(f"Camera pose from {p['source']} ('{topic}'); the mount from /tf_static "
                               f"({p['base_frame']} -> {p['camera_frame']}), else {p['mount_xyz']} "
                               f"{p['mount_quaternion']}")

    def _on_frame(self, info: CameraInfo) -> None:
        self._waiting.setdefault(stamp_ns(info.header), time.monotonic_ns())
        self._retry()

    def _retry(self) -> None:
        """Publish the waiting stamps TF can now place; drop those that waited ``tf_wait``.

        For its first ``tf_wait`` seconds the node does not fall back on the YAML's mount: a driver's
        latched /tf_static can arrive after the first frames.
        """
        now = time.monotonic_ns()
        mount = mount_of(self._tf.buffer, self._frames, fallback=self._yaml_mount)
        if not mount.from_tf and now - self._started < self.p['tf_wait'] * 1e9:
            return
        self._announce(mount)
        for stamp, since in list(self._waiting.items()):
            try:
                camera = camera_at(self._tf.buffer, self._frames, stamp=stamp, fallback=self._yaml_mount)
            except TransformError as exc:
                if now - since >= self.p['tf_wait'] * 1e9:
                    del self._waiting[stamp]
                    self.get_logger().error(f'Dropped the frame at {stamp / 1e9:.3f} s: no camera pose ({exc})')
                continue
            del self._waiting[stamp]
            self._publish(camera, stamp=stamp, frame_id=self._frames.world)

    def _on_base(self, msg) -> None:
        pose = msg.pose.pose if isinstance(msg, (Odometry, PoseWithCovarianceStamped)) else msg.pose
        try:
            base = pose_from_msg(pose)
        except ValueError as exc:
            self.get_logger().error(f'Dropped a base pose: {exc}')
            return
        problem = position_problem(base.position)
        if problem is not None:
            self.get_logger().error(f'Dropped a base pose: {problem}')
            return
        frame_id = msg.header.frame_id or self.p['map_frame']
        if frame_id != self.p['map_frame'] and not self._warned_frame:
            self._warned_frame = True
            self.get_logger().warning(f"The base poses are in '{frame_id}', not the map frame "
                                      f"'{self.p['map_frame']}': goals are off by what lies between (source: tf "
                                      'composes map -> odom -> base_link)')
        mount = self._announce(mount_of(self._tf.buffer, self._frames, fallback=self._yaml_mount))
        self._publish(camera_in_map(base, mount.mount), stamp=stamp_ns(msg.header), frame_id=frame_id)

    def _announce(self, mount: MountSource) -> MountSource:
        """Say in the log where the mount comes from when that changed."""
        if mount.from_tf != self._mount_from_tf:
            self._mount_from_tf = mount.from_tf
            origin = '/tf_static' if mount.from_tf else 'the YAML (TF does not connect the two)'
            xyz = ', '.join(f'{v:.3f}' for v in mount.mount.translation)
            self.get_logger().info(f"The mount {self._frames.base} -> {self._frames.camera} comes from {origin}: "
                                   f'[{xyz}] m')
        return mount

    def _publish(self, camera: Pose, *, stamp: int, frame_id: str) -> None:
        out = PoseStamped()
        out.header.stamp, out.header.frame_id = time_of_ns(stamp), frame_id
        out.pose = pose_msg(camera)
        self._publisher.publish(out)


def main(args: list[str] | None = None) -> int:
    return node_runtime.run_node(args, executable='camera_pose', summary=__doc__.strip(), params=PARAMS,
                                 factory=CameraPoseNode)


if __name__ == '__main__':
    sys.exit(main())
