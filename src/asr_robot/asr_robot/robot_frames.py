"""Where a robot's camera is, from TF: map -> base_link at a frame's stamp, composed with base_link -> camera.

REP-105's frames: ``map`` (localisation, e.g. AMCL or slam_toolbox publishing map -> odom),
``odom`` (odometry, odom -> base_link) and ``base_link``; the camera's optical frame
(``rgb_camera_link`` for the Azure Kinect driver) hangs below base_link on ``/tf_static``.
When TF does not connect base_link to the camera (no driver's static transforms), the mount of
the YAML stands in. No rclpy: a TransformBuffer in, poses out.
"""

from __future__ import annotations

from typing import NamedTuple

from asr_common.camera_mount import Mount, camera_in_map
from asr_common.geometry import Pose
from asr_common.tf_buffer import ConnectivityError, TransformBuffer


class RobotFrames(NamedTuple):
    """The frame names: the world the map is built in, the base, the camera's optical frame."""

    world: str = 'map'
    base: str = 'base_link'
    camera: str = 'rgb_camera_link'


class MountSource(NamedTuple):
    mount: Mount
    from_tf: bool


def mount_of(buffer: TransformBuffer, frames: RobotFrames, *, fallback: Mount) -> MountSource:
    """base_link -> camera from TF when TF connects them, else ``fallback`` (the YAML's mount)."""
    try:
        transform = buffer.lookup(target=frames.base, source=frames.camera)
    except ConnectivityError:
        return MountSource(fallback, False)
    return MountSource(Mount(transform.rotation, transform.translation), True)


def camera_at(buffer: TransformBuffer, frames: RobotFrames, *, stamp: int, fallback: Mount) -> Pose:
    """The camera's pose in ``frames.world`` at ``stamp``; a TransformError when TF cannot give it (yet)."""
    mount = mount_of(buffer, frames, fallback=fallback)
    if mount.from_tf:
        return buffer.lookup(target=frames.world, source=frames.camera, stamp=stamp).as_pose()
    base = buffer.lookup(target=frames.world, source=frames.base, stamp=stamp).as_pose()
    return camera_in_map(base, mount.mount)
