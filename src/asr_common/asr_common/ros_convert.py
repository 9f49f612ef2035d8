"""numpy <-> ROS message conversions shared by the node modules (message classes only, no Node)."""

from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Quaternion
from geometry_msgs.msg import Pose as PoseMsg
from sensor_msgs.msg import CameraInfo, Image

from asr_common.geometry import Intrinsics, Pose, quaternion_xyzw, rotation_from_quaternion

_NS = 1_000_000_000


def stamp_at(seconds: float) -> Time:
    """A builtin_interfaces/Time of ``seconds``."""
    return time_of_ns(int(round(seconds * _NS)))


def time_of_ns(nanoseconds: int) -> Time:
    """A builtin_interfaces/Time of ``nanoseconds``."""
    return Time(sec=nanoseconds // _NS, nanosec=nanoseconds % _NS)


def image_msg(array: np.ndarray, encoding: str, header) -> Image:
    height, width = array.shape[:2]
    data = np.ascontiguousarray(array)
    return Image(header=header, height=height, width=width, encoding=encoding, is_bigendian=0,
                 step=data.strides[0], data=data.tobytes())


def camera_info_msg(k: Intrinsics, header) -> CameraInfo:
    msg = CameraInfo(header=header, width=k.width, height=k.height, distortion_model='plumb_bob')
    msg.d = [0.0] * 5
    msg.k = k.k
    msg.r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    msg.p = [k.fx, 0.0, k.cx, 0.0, 0.0, k.fy, k.cy, 0.0, 0.0, 0.0, 1.0, 0.0]
    return msg


def ns_of_time(time: Time) -> int:
    """A builtin_interfaces/Time in nanoseconds."""
    return time.sec * _NS + time.nanosec


def stamp_ns(header) -> int:
    """A header's stamp in nanoseconds."""
    return ns_of_time(header.stamp)


def pose_msg(pose: Pose) -> PoseMsg:
    x, y, z, w = quaternion_xyzw(pose.rotation)
    p = pose.position
    return PoseMsg(position=Point(x=float(p[0]), y=float(p[1]), z=float(p[2])),
                   orientation=Quaternion(x=float(x), y=float(y), z=float(z), w=float(w)))


def pose_from_msg(msg: PoseMsg) -> Pose:
    """A camera pose from a geometry_msgs/Pose; raises ValueError for a degenerate orientation."""
    q = np.array([msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w])
    position = np.array([msg.position.x, msg.position.y, msg.position.z])
    if not np.all(np.isfinite(position)):
        return Pose(np.full((3, 3), np.nan), position)
    return Pose(rotation_from_quaternion(q), position)
