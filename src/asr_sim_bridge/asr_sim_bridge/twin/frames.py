"""The twin's frame tree: the camera's chain on the base (/tf_static) and a drifting map -> odom (/tf).

The chain is laid out as the Azure Kinect driver's description lays it out (base_link ->
camera_base -> depth_camera_link -> rgb_camera_link, the colour camera's optical frame): the
housing on a mast with an offset and a small downward tilt, the depth camera inside it looking
along the housing's x, tilted as the sensor's depth camera is, and the colour camera a few
centimetres beside it, tilted back. Whatever the steps, they compose to ``mount``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.spatial.transform import Rotation

from asr_common.camera_mount import FORWARD_OPTICAL_XYZW, Mount
from asr_common.tf_buffer import Transform

DEPTH_TILT = np.deg2rad(6.0)  # the Azure Kinect's depth camera looks 6 degrees below its housing's axis


class StaticEdge(NamedTuple):
    """One /tf_static transform: parent <- child."""

    parent: str
    child: str
    transform: Transform


class Drift(NamedTuple):
    """How a localisation's map -> odom moves as the odometry drifts: a yaw and an offset growing in time."""

    yaw_rate: float = 0.0  # rad/s
    velocity: tuple[float, float] = (0.0, 0.0)  # m/s, in the map's x and y

    def map_from_odom(self, seconds: float) -> Transform:
        rotation = Rotation.from_euler('z', self.yaw_rate * seconds).as_matrix()
        return Transform(rotation, np.array([*self.velocity, 0.0]) * seconds)


NO_DRIFT = Drift()
SLOW_DRIFT = Drift(yaw_rate=0.002, velocity=(0.004, -0.003))  # 0.12 rad and 0.3 m over a minute


def tilted_mount(*, xyz: tuple[float, float, float], tilt: float) -> Mount:
    """base_link -> optical frame of a camera at ``xyz`` looking along the base's x, pitched ``tilt`` rad down."""
    optical = Rotation.from_quat(FORWARD_OPTICAL_XYZW)
    pitch_down = Rotation.from_euler('y', tilt)  # about the base's y: +x tips toward -z
    return Mount((pitch_down * optical).as_matrix(), np.asarray(xyz, float))


def kinect_chain(mount: Mount, *, base_frame: str = 'base_link',
                 prefix: str = '') -> list[StaticEdge]:
    """The three static edges from ``base_frame`` to ``rgb_camera_link`` whose product is ``mount``."""
    housing = Transform(Rotation.from_euler('y', _pitch_of(mount)).as_matrix(),
                        mount.translation + np.array([0.0, 0.0, -0.02]))
    depth = Transform((Rotation.from_euler('y', DEPTH_TILT) * Rotation.from_quat(FORWARD_OPTICAL_XYZW)).as_matrix(),
                      np.array([0.0, 0.0, 0.0018]))
    whole = Transform(mount.rotation, mount.translation)
    colour = housing.then(depth).inverse().then(whole)
    return [StaticEdge(base_frame, f'{prefix}camera_base', housing),
            StaticEdge(f'{prefix}camera_base', f'{prefix}depth_camera_link', depth),
            StaticEdge(f'{prefix}depth_camera_link', f'{prefix}rgb_camera_link', colour)]


def _pitch_of(mount: Mount) -> float:
    forward = mount.rotation[:, 2]
    return float(np.arctan2(-forward[2], np.hypot(forward[0], forward[1])))
