"""What a robot learns from motions that were blocked: ways, goals and places it avoids afterwards.

The voxel map (0.3 m) cannot tell whether the robot's body fits past a door jamb or
along a wall whose voxels rays carved free; the bridge checks every step against the
scene and stops a motion at its last safe step. These functions turn such a stop into
what later decisions avoid. Message-free: observations and numpy arrays only.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from asr_common.geometry import Pose
from asr_policy.choice import Observation

Segment = tuple[np.ndarray, np.ndarray]


class Avoided(NamedTuple):
    """What the robot learnt to avoid for the rest of the episode, while another viewpoint is left."""

    goals: list[np.ndarray] = []  # goals whose motion was blocked or refused
    segments: list[Segment] = []  # path segments a motion was blocked on after it had set off
    places: list[np.ndarray] = []  # where a blocked step would have taken the robot (``blocked_place``)


def without_segments(seen: Observation, blocked: list[Segment], *, tolerance: float = 1e-3) -> Observation:
    """The observation without the edges the robot found blocked (their end points, in either order)."""
    if not blocked or not len(seen.edges):
        return seen
    a, b = seen.positions[seen.edges[:, 0]], seen.positions[seen.edges[:, 1]]

    def near(points: np.ndarray, point: np.ndarray) -> np.ndarray:
        return np.linalg.norm(points - point, axis=1) <= tolerance
    keep = np.ones(len(seen.edges), bool)
    for start, end in blocked:
        keep &= ~((near(a, start) & near(b, end)) | (near(a, end) & near(b, start)))
    return _keep_edges(seen, keep)


def without_headings(seen: Observation, blocked: list[Segment], *, cone: float = np.radians(30.0),
                     tolerance: float = 0.05) -> Observation:
    """The observation without the robot's edges that set off within ``cone`` of a heading found blocked.

    A first step that was blocked means an obstacle the map does not show lies ahead;
    every way that sets off in about that direction meets it too. On an apartment test
    scene the robot tried five candidates in a row within 3 degrees of one blocked
    heading, each straight from where it stood, and the episode ended.
    """
    if not blocked or not len(seen.edges):
        return seen
    robot = seen.positions[seen.robot_node]
    headings = [end - start for start, end in blocked if np.linalg.norm(start - robot) <= tolerance]
    if not headings:
        return seen
    own = (seen.edges == seen.robot_node).any(1)
    other = np.where(seen.edges[:, 0] == seen.robot_node, seen.edges[:, 1], seen.edges[:, 0])
    near_blocked = (_units(seen.positions[other] - robot) @ _units(np.stack(headings)).T >= np.cos(cone)).any(1)
    keep = ~(own & near_blocked)
    return _keep_edges(seen, keep)


def _units(vectors: np.ndarray) -> np.ndarray:
    return vectors / np.maximum(np.linalg.norm(vectors, axis=1, keepdims=True), 1e-9)


def without_goals(seen: Observation, failed: list[np.ndarray], *, radius: float = 0.3) -> Observation:
    """The observation without the edges of candidates within ``radius`` of a goal the robot failed to reach."""
    if not failed or not len(seen.edges) or not len(seen.candidate_nodes):
        return seen
    points = seen.positions[seen.candidate_nodes]
    near = (np.linalg.norm(points[:, None, :] - np.asarray(failed)[None], axis=2) <= radius).any(1)
    dropped = np.asarray(seen.candidate_nodes)[near]
    keep = ~np.isin(seen.edges, dropped).any(1)
    return _keep_edges(seen, keep)


def without_places(seen: Observation, places: list[np.ndarray], *, radius: float) -> Observation:
    """The observation without the edges that pass within ``radius`` of a place a step was blocked at.

    A blocked step means an obstacle the map does not show lies about there; every way
    past it meets the obstacle too, whichever nodes it joins. On an apartment test scene
    22 motions were blocked at one wall, each along another edge, while the avoided goals
    and segments grew.
    """
    if not places or not len(seen.edges) or radius <= 0:
        return seen
    a, b = seen.positions[seen.edges[:, 0]], seen.positions[seen.edges[:, 1]]
    keep = np.ones(len(seen.edges), bool)
    for place in places:
        keep &= np.linalg.norm(_closest_points(a, b, place) - place, axis=1) > radius
    return _keep_edges(seen, keep)


def _closest_points(a: np.ndarray, b: np.ndarray, point: np.ndarray) -> np.ndarray:
    """The point of each segment a[i] -> b[i] (rows) nearest to ``point``."""
    ab = b - a
    t = np.clip(np.einsum('ij,ij->i', point - a, ab) / np.maximum(np.einsum('ij,ij->i', ab, ab), 1e-12), 0.0, 1.0)
    return a + t[:, None] * ab


def first_step_segments(start: np.ndarray, waypoints: list[Pose], *, step: float) -> list[Segment]:
    """The path's segments that its first step of ``step`` metres runs along."""
    points = _polyline(start, waypoints)
    segments, travelled = [], 0.0
    for a, b in zip(points[:-1], points[1:]):
        segments.append((a, b))
        travelled += float(np.linalg.norm(b - a))
        if travelled >= step:
            break
    return segments


def _nearest_foot(points: list[np.ndarray], here: np.ndarray) -> tuple[int, np.ndarray]:
    """The segment of the polyline ``points`` nearest to ``here``, and the point of it nearest to ``here``."""
    feet = _closest_points(np.array(points[:-1]), np.array(points[1:]), here)
    k = int(np.argmin(np.linalg.norm(feet - here, axis=1)))
    return k, feet[k]


def _polyline(start: np.ndarray, waypoints: list[Pose]) -> list[np.ndarray]:
    return [np.asarray(start, float), *(np.asarray(w.position, float) for w in waypoints)]


def blocked_segment(start: np.ndarray, waypoints: list[Pose], here: np.ndarray) -> Segment:
    """The segment of the path start -> waypoints nearest to ``here``, where a blocked motion stopped."""
    points = _polyline(start, waypoints)
    k, _ = _nearest_foot(points, np.asarray(here, float))
    return points[k], points[k + 1]


def blocked_place(start: np.ndarray, waypoints: list[Pose], here: np.ndarray, *, step: float) -> np.ndarray:
    """Where the blocked step from ``here`` would have ended: ``step`` metres on along the path start -> waypoints."""
    points = _polyline(start, waypoints)
    k, position = _nearest_foot(points, np.asarray(here, float))
    left = step
    for end in points[k + 1:]:
        remaining = float(np.linalg.norm(end - position))
        if remaining >= left:
            return position + (end - position) * (left / max(remaining, 1e-12))
        left -= remaining
        position = end
    return position


def _keep_edges(seen: Observation, keep: np.ndarray) -> Observation:
    """The observation with only the edges (and their lengths) that ``keep`` marks."""
    return seen._replace(edges=seen.edges[keep], lengths=seen.lengths[keep])
