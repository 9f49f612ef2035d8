"""The camera's pose from TF: map -> odom -> base_link at the frame's stamp, then the mount from /tf_static or YAML."""

from __future__ import annotations

import numpy as np
import pytest

from asr_common.camera_mount import FORWARD_OPTICAL_XYZW, camera_in_map, mount_from
from asr_common.geometry import Pose, body_rotation
from asr_common.tf_buffer import ExtrapolationError, Transform, TransformBuffer
from asr_robot.robot_frames import RobotFrames, camera_at, mount_of

S = 10**9
FRAMES = RobotFrames()
YAML_MOUNT = mount_from(xyz=[0.0, 0.0, 1.2], quaternion_xyzw=FORWARD_OPTICAL_XYZW)
DRIVER_MOUNT = mount_from(xyz=[0.15, 0.02, 1.05], quaternion_xyzw=FORWARD_OPTICAL_XYZW)


def robot_tf(*, with_mount: bool) -> TransformBuffer:
    buffer = TransformBuffer()
    for second in (0, 1):
        buffer.set_transform(parent='map', child='odom', stamp=second * S, static=False,
                             transform=Transform(body_rotation(0.1), np.array([0.5, -0.2, 0.0])))  # localisation
        buffer.set_transform(parent='odom', child='base_link', stamp=second * S, static=False,
                             transform=Transform(body_rotation(0.0), np.array([float(second), 0.0, 0.0])))
    if with_mount:
        buffer.set_transform(parent='base_link', child='rgb_camera_link', stamp=0, static=True,
                             transform=Transform(DRIVER_MOUNT.rotation, DRIVER_MOUNT.translation))
    return buffer


def base_at(seconds: float) -> Pose:
    """map -> base_link: odometry's x, carried by map -> odom."""
    yaw = body_rotation(0.1)
    return Pose(yaw, np.array([0.5, -0.2, 0.0]) + yaw @ np.array([seconds, 0.0, 0.0]))


@pytest.mark.parametrize('with_mount', [True, False])
def test_the_camera_is_in_map_at_the_frames_stamp_through_odom(with_mount: bool) -> None:
    buffer = robot_tf(with_mount=with_mount)
    camera = camera_at(buffer, FRAMES, stamp=int(0.25 * S), fallback=YAML_MOUNT)
    expected = camera_in_map(base_at(0.25), DRIVER_MOUNT if with_mount else YAML_MOUNT)
    np.testing.assert_allclose(camera.position, expected.position, atol=1e-12)
    np.testing.assert_allclose(camera.rotation, expected.rotation, atol=1e-12)
    assert mount_of(buffer, FRAMES, fallback=YAML_MOUNT).from_tf == with_mount


def test_a_frame_newer_than_the_odometry_waits_with_an_extrapolation_error() -> None:
    with pytest.raises(ExtrapolationError, match="'odom' -> 'base_link'"):
        camera_at(robot_tf(with_mount=True), FRAMES, stamp=int(1.2 * S), fallback=YAML_MOUNT)
