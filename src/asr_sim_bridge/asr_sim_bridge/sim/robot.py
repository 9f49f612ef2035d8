"""The simulated robot: follows goals and paths in fixed steps, one frame per step, checked against the scene.

Free-flying mode moves the camera anywhere in free space; ground mode keeps it at the
reach's height above the floor under it, within its pitch range, the floor rising or
falling by at most ``max_climb`` per step (stairs work, a table is an obstacle: asr_common.
ground_reach). Motion profiles give speed, acceleration and camera limits.
"""

from __future__ import annotations

from enum import Enum
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
import open3d as o3d

from asr_common.geometry import Pose, yaw_pitch

if TYPE_CHECKING:
    from asr_common.ground_reach import GroundReach
    from asr_sim_bridge.sim.scene import Scene


class Mode(Enum):
    """How the camera may move."""

    FREE_FLYING = 'free_flying'
    GROUND = 'ground'


class MotionProfile(NamedTuple):
    """Speed and camera limits of a robot."""

    name: str
    speed: float  # m/s
    acceleration: float | None  # m/s^2; None: speed reached at once
    height_range: tuple[float, float] | None  # camera height limits above the floor (ground) or world z
    pitch_limit: float | None  # radians either way
    turn_rate: float = np.pi / 2  # rad/s when turning on the spot


SIM_MOTION = MotionProfile('sim', 1.0, None, None, None)
REAL_MOTION = MotionProfile('real', 0.5, 0.2, (0.4, 1.5), np.radians(30.0))
MOTION_PROFILES = {p.name: p for p in (SIM_MOTION, REAL_MOTION)}


class Step(NamedTuple):
    """One executed step: the new pose, the distance moved and the time it took."""

    pose: Pose
    distance: float
    duration: float


class Outcome(NamedTuple):
    """How a motion ended: reached, blocked (with why) or out of budget."""

    steps: list[Step]
    reached: bool
    reason: str  # empty when reached


def slerp_yaw_pitch(start: Pose, goal: Pose, fraction: float) -> tuple[float, float]:
    """Heading and pitch a fraction of the way from ``start`` to ``goal`` (shortest turn)."""
    y0, p0 = yaw_pitch(start)
    y1, p1 = yaw_pitch(goal)
    turn = (y1 - y0 + np.pi) % (2 * np.pi) - np.pi
    return y0 + fraction * turn, p0 + fraction * (p1 - p0)


class PathMark(NamedTuple):
    """A step's position on a polyline, the segment it lies on and how far along that segment."""

    position: np.ndarray
    segment: int
    fraction: float


def step_marks(start: np.ndarray, waypoints: list[np.ndarray], *, step: float) -> list[PathMark]:
    """Marks every ``step`` metres along the polyline start -> waypoints, ending on the last."""
    points = [np.asarray(start, float)] + [np.asarray(w, float) for w in waypoints]
    lengths = [float(np.linalg.norm(b - a)) for a, b in zip(points[:-1], points[1:])]
    total = sum(lengths)
    if total < 1e-9:
        return []
    marks = list(np.arange(step, total, step)) + [total]
    if len(marks) > 1 and total - marks[-2] < 1e-6:
        marks.pop(-2)
    cumulative = np.concatenate([[0.0], np.cumsum(lengths)])
    result = []
    for s in marks:
        k = min(int(np.searchsorted(cumulative, s, side='right')) - 1, len(lengths) - 1)
        while lengths[k] <= 0 and k > 0:  # a mark at a zero-length segment belongs to the one before
            k -= 1
        t = min((s - cumulative[k]) / lengths[k], 1.0) if lengths[k] > 0 else 1.0
        result.append(PathMark(points[k] + t * (points[k + 1] - points[k]), k, float(t)))
    return result


def step_positions(start: np.ndarray, waypoints: list[np.ndarray], *, step: float) -> list[np.ndarray]:
    """Positions every ``step`` metres along the polyline start -> waypoints, ending on the last."""
    return [mark.position for mark in step_marks(start, waypoints, step=step)]


def step_durations(distances: list[float], profile: MotionProfile) -> list[float]:
    """Time of each step for a trapezoidal speed profile that starts and ends at rest."""
    if profile.acceleration is None:
        return [d / profile.speed for d in distances]
    v, a = profile.speed, profile.acceleration
    total = sum(distances)
    ramp = min(v * v / (2 * a), total / 2)
    peak = np.sqrt(2 * a * ramp)

    def time_at(s: float) -> float:
        if s <= ramp:
            return np.sqrt(2 * s / a)
        if s <= total - ramp:
            return peak / a + (s - ramp) / peak
        return peak / a + (total - 2 * ramp) / peak + (peak - np.sqrt(max(peak**2 - 2 * a * (s - total + ramp), 0))) / a

    marks = np.cumsum([0.0] + distances)
    times = [time_at(float(s)) for s in marks]
    return [b - a for a, b in zip(times[:-1], times[1:])]


class CollisionChecker:
    """Clearance of camera positions and of the straight moves between them.

    With a ``body`` (a ground robot's), the column from the camera down to ``body`` metres
    below it must be clear too: the camera above a table is free, the base under it is not.
    """

    BODY_SAMPLE = 0.2  # metres between the column's points: with the 0.15 m radius, no slab slips between

    def __init__(self, scene: Scene, *, radius: float = 0.15, sample: float = 0.05, body: float = 0.0) -> None:
        self.scene = scene
        self.radius = radius
        self.body = body
        self._sample = sample
        self._raycaster = scene.raycasting_scene()

    def clearance(self, points: np.ndarray) -> np.ndarray:
        """Distance (N,) from each point to the nearest surface."""
        query = o3d.core.Tensor(np.atleast_2d(points).astype(np.float32))
        return self._raycaster.compute_distance(query).numpy()

    def free(self, points: np.ndarray) -> np.ndarray:
        """Camera positions in the scene's free space, ``radius`` from any surface (their body's column too)."""
        points = np.atleast_2d(points)
        drops = np.append(np.arange(0.0, self.body, self.BODY_SAMPLE), self.body) if self.body > 0 else np.zeros(1)
        column = (points[:, None, :] - drops[None, :, None] * np.array([0.0, 0.0, 1.0])).reshape(-1, 3)
        clear = self.scene.free_space.contains(column) & (self.clearance(column) >= self.radius)
        return clear.reshape(len(points), len(drops)).all(axis=1)

    def move_is_free(self, a: np.ndarray, b: np.ndarray) -> bool:
        """Whether the straight move a -> b keeps its clearance all the way."""
        count = max(2, int(np.ceil(np.linalg.norm(b - a) / self._sample)) + 1)
        samples = a + np.linspace(0.0, 1.0, count)[:, None] * (b - a)
        return bool(self.free(samples).all())

    def floor_below(self, point: np.ndarray, *, reach: float) -> float | None:
        """Height of the first surface below ``point`` within ``reach``, or None."""
        ray = np.array([[*point, 0.0, 0.0, -1.0]], dtype=np.float32)
        t = float(self._raycaster.cast_rays(o3d.core.Tensor(ray))['t_hit'].numpy()[0])
        return float(point[2] - t) if t <= reach else None


def ground_checker(scene: Scene, reach: GroundReach) -> CollisionChecker:
    """A ground robot's checker: its base clear from a step's height over the floor (radius included) to the camera."""
    checker = CollisionChecker(scene)
    checker.body = reach.camera_height - reach.max_climb - checker.radius
    return checker
