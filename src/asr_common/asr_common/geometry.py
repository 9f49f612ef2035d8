"""Camera geometry shared by every package: poses, pinhole intrinsics, headings and quaternions.

A camera pose maps the optical frame (z forward, x right, y down) to the world
frame ``map`` (z up, as REP 103 has it). Intrinsics are in pixels of one image size.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

# Columns: the optical frame's x, y, z axes expressed in the body frame (x forward, y left, z up).
OPTICAL_IN_BODY = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


class Pose(NamedTuple):
    """Camera-to-world transform: rotation (3, 3) and position (3,), metres."""

    rotation: np.ndarray
    position: np.ndarray

    @property
    def forward(self) -> np.ndarray:
        """Viewing direction (optical z) in the world."""
        return self.rotation[:, 2]


class Intrinsics(NamedTuple):
    """Pinhole intrinsics in pixels of a ``width`` x ``height`` image (the one type for every camera)."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    def scaled(self, width: int, height: int) -> Intrinsics:
        """The same camera at another image size (pixel centres stay pixel centres)."""
        sx, sy = width / self.width, height / self.height
        return Intrinsics(width=width, height=height, fx=self.fx * sx, fy=self.fy * sy,
                          cx=(self.cx + 0.5) * sx - 0.5, cy=(self.cy + 0.5) * sy - 0.5)

    @property
    def k(self) -> list[float]:
        """The row-major 3x3 camera matrix, as sensor_msgs/CameraInfo carries it."""
        return [self.fx, 0.0, self.cx, 0.0, self.fy, self.cy, 0.0, 0.0, 1.0]


def pinhole(*, width: int, height: int, hfov_deg: float, vfov_deg: float) -> Intrinsics:
    """Intrinsics for a field of view, principal point at the image centre."""
    fx = width / (2.0 * np.tan(np.radians(hfov_deg) / 2.0))
    fy = height / (2.0 * np.tan(np.radians(vfov_deg) / 2.0))
    return Intrinsics(width=width, height=height, fx=fx, fy=fy, cx=(width - 1) / 2.0, cy=(height - 1) / 2.0)


def body_rotation(yaw: float, pitch: float = 0.0) -> np.ndarray:
    """Body-to-world rotation for a heading (about z) and a pitch (positive looks down)."""
    cy, sy, cp, sp = np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch)
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    return rz @ ry


def camera_pose(position: np.ndarray, *, yaw: float, pitch: float = 0.0) -> Pose:
    """The optical-frame pose of a camera at ``position`` looking along yaw and pitch."""
    return Pose(body_rotation(yaw, pitch) @ OPTICAL_IN_BODY, np.asarray(position, dtype=float))


def yaw_pitch(pose: Pose) -> tuple[float, float]:
    """Heading and pitch (positive down) of a camera pose's viewing direction."""
    f = pose.forward
    return float(np.arctan2(f[1], f[0])), float(-np.arcsin(np.clip(f[2], -1.0, 1.0)))


def quaternion_xyzw(rotation: np.ndarray) -> np.ndarray:
    """Unit quaternion (x, y, z, w) of a rotation matrix, w >= 0."""
    m = rotation
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    if trace > 0:
        s = 2.0 * np.sqrt(trace + 1.0)
        q = np.array([(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s])
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k])
        q = np.empty(4)
        q[i] = 0.25 * s
        q[j] = (m[j, i] + m[i, j]) / s
        q[k] = (m[k, i] + m[i, k]) / s
        q[3] = (m[k, j] - m[j, k]) / s
    q /= np.linalg.norm(q)
    return q if q[3] >= 0 else -q


def rotation_from_quaternion(q_xyzw: np.ndarray) -> np.ndarray:
    """Rotation matrix of a quaternion (x, y, z, w); raises ValueError for a zero or NaN one."""
    q = np.asarray(q_xyzw, dtype=float)
    norm = np.linalg.norm(q)
    if not np.isfinite(norm) or norm < 1e-9:
        raise ValueError('orientation is not a valid quaternion')
    x, y, z, w = q / norm
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def rotation_angle(a: np.ndarray, b: np.ndarray) -> float:
    """Radians between two rotation matrices (the angle of the rotation from one to the other)."""
    return float(np.arccos(np.clip((np.trace(a.T @ b) - 1.0) / 2.0, -1.0, 1.0)))


MAX_POSITION_M = 1e6  # farther from the origin is a corrupt message, not a robot's pose or goal


def position_problem(position) -> str | None:
    """Why ``position`` is no robot's position or goal (not finite, more than 1000 km away), or None."""
    position = np.asarray(position, dtype=float)
    if not np.all(np.isfinite(position)):
        return 'its position is not finite'
    if np.max(np.abs(position)) > MAX_POSITION_M:
        return f'its position is more than {MAX_POSITION_M:g} m from the origin'
    return None
