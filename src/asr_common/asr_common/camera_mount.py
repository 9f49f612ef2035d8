"""The camera's optical-frame pose in the map from the robot base's pose and the fixed mount between them.

A real robot knows where its base is (odometry, odom -> base_link, or a SLAM pose) and where
the camera sits on it (base_link -> rgb_camera_link, the Azure Kinect driver's optical frame:
z forward, x right, y down). The mapping takes the camera's pose, so the two are composed here.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from asr_common.errors import ConfigError
from asr_common.geometry import Pose, rotation_from_quaternion

# Optical axes looking along the base's x: x_opt = -y_base, y_opt = -z_base, z_opt = x_base.
FORWARD_OPTICAL_XYZW = (-0.5, 0.5, -0.5, 0.5)


class Mount(NamedTuple):
    """base_link -> camera optical frame: rotation (3, 3) and translation (3,), metres."""

    rotation: np.ndarray
    translation: np.ndarray


def mount_from(*, xyz: Sequence[float], quaternion_xyzw: Sequence[float]) -> Mount:
    """A mount from a translation and a unit quaternion (x, y, z, w); ConfigError when either is malformed."""
    t = np.asarray(xyz, dtype=float)
    q = np.asarray(quaternion_xyzw, dtype=float)
    if t.shape != (3,) or not np.all(np.isfinite(t)):
        raise ConfigError(f'The camera mount translation must be three finite numbers [x, y, z], not {list(xyz)}.')
    if q.shape != (4,) or not np.all(np.isfinite(q)) or not 0.9 < np.linalg.norm(q) < 1.1:
        raise ConfigError('The camera mount rotation must be a unit quaternion [x, y, z, w], '
                          f'not {list(quaternion_xyzw)}.')
    return Mount(rotation_from_quaternion(q / np.linalg.norm(q)), t)


def camera_in_map(base: Pose, mount: Mount) -> Pose:
    """The camera's pose in the map for a base pose in the map: base * mount."""
    return Pose(base.rotation @ mount.rotation, base.position + base.rotation @ mount.translation)


def base_in_map(camera: Pose, mount: Mount) -> Pose:
    """The base pose that puts the camera at ``camera``: camera * mount^-1 (a simulated base's odometry)."""
    rotation = camera.rotation @ mount.rotation.T
    return Pose(rotation, camera.position - rotation @ mount.translation)


def base_goal(camera: Pose, mount: Mount, *, floor_z: float = 0.0) -> Pose:
    """The base pose a ground robot takes to put its camera at ``camera``: yaw only, on the floor.

    The yaw turns the mount's viewing heading onto the camera's, so a view whose pitch or height
    the mount cannot give still gets the base under it, looking its way.
    """
    heading_in_map = np.arctan2(camera.forward[1], camera.forward[0])
    forward_in_base = mount.rotation[:, 2]
    yaw = heading_in_map - np.arctan2(forward_in_base[1], forward_in_base[0])
    c, s = np.cos(yaw), np.sin(yaw)
    rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    position = camera.position - rotation @ mount.translation
    return Pose(rotation, np.array([position[0], position[1], floor_z]))
