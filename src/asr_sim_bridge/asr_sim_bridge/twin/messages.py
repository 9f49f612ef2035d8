"""The twin's TF, odometry and plan messages (tf2_msgs, nav_msgs), as a driver and a Nav2 base send them."""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import PoseStamped, TransformStamped
from nav_msgs.msg import Odometry, Path
from std_msgs.msg import Header
from tf2_msgs.msg import TFMessage

from asr_common.geometry import Pose, quaternion_xyzw
from asr_common.ros_convert import pose_msg
from asr_common.tf_buffer import Transform
from asr_sim_bridge.twin.frames import StaticEdge


def transform_msg(transform: Transform, *, parent: str, child: str, stamp) -> TransformStamped:
    msg = TransformStamped(header=Header(stamp=stamp, frame_id=parent), child_frame_id=child)
    t, q = msg.transform.translation, msg.transform.rotation
    t.x, t.y, t.z = (float(v) for v in transform.translation)
    q.x, q.y, q.z, q.w = (float(v) for v in quaternion_xyzw(transform.rotation))
    return msg


def static_message(edges: list[StaticEdge], *, stamp) -> TFMessage:
    """/tf_static: every edge of the camera's chain in one latched message, as robot_state_publisher sends it."""
    return TFMessage(transforms=[transform_msg(e.transform, parent=e.parent, child=e.child, stamp=stamp)
                                 for e in edges])


def odometry_message(odom_base: Transform, *, velocity: np.ndarray, turn_rate: float = 0.0, stamp, odom_frame: str,
                     base_frame: str) -> Odometry:
    """The base's odometry: its pose in ``odom_frame``, its velocity and yaw rate in its own frame."""
    msg = Odometry(header=Header(stamp=stamp, frame_id=odom_frame), child_frame_id=base_frame)
    msg.pose.pose = pose_msg(odom_base.as_pose())
    msg.twist.twist.linear.x, msg.twist.twist.linear.y, msg.twist.twist.linear.z = (float(v) for v in velocity)
    msg.twist.twist.angular.z = float(turn_rate)
    return msg


def plan_message(points: list[np.ndarray], *, stamp, frame: str) -> Path:
    """Nav2's ``plan``: the base's path, each pose facing the next."""
    header = Header(stamp=stamp, frame_id=frame)
    poses = []
    for k, point in enumerate(points):
        ahead = points[min(k + 1, len(points) - 1)] - points[max(k - 1, 0) if k == len(points) - 1 else k]
        yaw = float(np.arctan2(ahead[1], ahead[0])) if np.linalg.norm(ahead[:2]) > 1e-9 else 0.0
        rotation = np.array([[np.cos(yaw), -np.sin(yaw), 0.0], [np.sin(yaw), np.cos(yaw), 0.0], [0.0, 0.0, 1.0]])
        poses.append(PoseStamped(header=header, pose=pose_msg(Pose(rotation, np.asarray(point, float)))))
    return Path(header=header, poses=poses)
