"""Scripted tours: visit every room of a built-in scene along collision-free paths through free space.

Paths are shortest paths on the free-space voxel graph (26-neighbourhood) restricted
to voxels with enough clearance, then thinned to waypoints every ``spacing`` metres.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from asr_common.errors import SceneError
from asr_common.geometry import Pose, camera_pose
from asr_sim_bridge.sim.builtin_scenes import CAMERA_HEIGHT
from asr_sim_bridge.sim.episode import SimRobot
from asr_sim_bridge.sim.robot import SIM_MOTION, CollisionChecker, Mode
from asr_sim_bridge.sim.scene import FreeSpace, Scene

_OFFSETS = np.array([(i, j, k) for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1) if (i, j, k) != (0, 0, 0)])


class VoxelPaths:
    """Shortest collision-free paths between points of a scene's free space."""

    def __init__(self, free_space: FreeSpace, *, clearance: float) -> None:
        self.free_space = free_space
        distance = ndimage.distance_transform_edt(free_space.free) * free_space.resolution
        self.mask = distance >= clearance
        self._index = -np.ones(self.mask.shape, dtype=np.int64)
        cells = np.argwhere(self.mask)
        self._index[tuple(cells.T)] = np.arange(len(cells))
        self._cells = cells
        rows, cols, weights = [], [], []
        shape = np.array(self.mask.shape)
        for offset in _OFFSETS:
            target = cells + offset
            ok = np.all((target >= 0) & (target < shape), axis=1)
            ok[ok] = self.mask[tuple(target[ok].T)]
            rows.append(np.flatnonzero(ok))
            cols.append(self._index[tuple(target[ok].T)])
            weights.append(np.full(ok.sum(), np.linalg.norm(offset) * free_space.resolution))
        n = len(cells)
        self._graph = coo_matrix((np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))),
                                 shape=(n, n)).tocsr()

    def nearest_cell(self, point: np.ndarray) -> int:
        """Graph index of the clear voxel nearest to ``point``."""
        centres = self.free_space.origin + (self._cells + 0.5) * self.free_space.resolution
        return int(np.argmin(np.linalg.norm(centres - point, axis=1)))

    def path(self, a: np.ndarray, b: np.ndarray, *, spacing: float = 0.6) -> list[np.ndarray]:
        """Waypoints from near ``a`` to near ``b`` (excluding a); raises ConfigError if unreachable."""
        source, target = self.nearest_cell(a), self.nearest_cell(b)
        _, predecessors = dijkstra(self._graph, indices=source, return_predecessors=True)
        if target != source and predecessors[target] < 0:
            raise SceneError(f'No collision-free path from {np.round(a, 2).tolist()} to {np.round(b, 2).tolist()}.')
        chain = [target]
        while chain[-1] != source:
            chain.append(int(predecessors[chain[-1]]))
        centres = self.free_space.origin + (self._cells[chain[::-1]] + 0.5) * self.free_space.resolution
        return self._thin(centres, spacing=spacing)

    def is_clear(self, point: np.ndarray) -> bool:
        """Whether ``point`` lies in free space with the planner's clearance."""
        idx = self.free_space.index(np.asarray(point, float)[None])[0]
        return bool(np.all((idx >= 0) & (idx < np.array(self.mask.shape))) and self.mask[tuple(idx)])

    def _clear_line(self, a: np.ndarray, b: np.ndarray) -> bool:
        count = max(2, int(np.ceil(np.linalg.norm(b - a) / (self.free_space.resolution / 2))) + 1)
        samples = a + np.linspace(0.0, 1.0, count)[:, None] * (b - a)
        idx = self.free_space.index(samples)
        inside = np.all((idx >= 0) & (idx < np.array(self.mask.shape)), axis=1)
        return bool(inside.all() and self.mask[tuple(idx.T)].all())

    def _thin(self, centres: np.ndarray, *, spacing: float) -> list[np.ndarray]:
        """Keep a waypoint where the straight line from the previous one would leave clear space."""
        picked, anchor, last = [], centres[0], 0
        for k in range(1, len(centres)):
            if np.linalg.norm(centres[k] - anchor) > spacing or not self._clear_line(anchor, centres[k]):
                anchor = centres[max(k - 1, last + 1)]
                last = max(k - 1, last + 1)
                picked.append(anchor)
        if not picked or np.linalg.norm(picked[-1] - centres[-1]) > 1e-9:
            picked.append(centres[-1])
        return picked


def with_headings(points: list[np.ndarray], start: np.ndarray) -> list[Pose]:
    """Camera poses at ``points``, each facing the way the path from ``start`` goes (level)."""
    poses, previous = [], start
    for point in points:
        direction = point - previous
        yaw = float(np.arctan2(direction[1], direction[0])) if np.linalg.norm(direction[:2]) > 1e-6 else 0.0
        poses.append(camera_pose(point, yaw=yaw))
        previous = point
    return poses


def look_around(centre: np.ndarray, *, entry: np.ndarray, radius: float, count: int,
                pitches: tuple[float, ...]) -> list[Pose]:
    """A ring of ``count`` poses around ``centre`` facing outward, starting nearest ``entry``, pitches in turn.

    The robot takes one frame per step and none while turning on the spot, so it looks
    around by walking a small ring rather than by rotating in place.
    """
    first = float(np.arctan2(*(entry - centre)[1::-1]))
    angles = first + np.arange(count) * 2 * np.pi / count
    return [camera_pose(centre + radius * np.array([np.cos(a), np.sin(a), 0.0]), yaw=float(a),
                        pitch=pitches[k % len(pitches)]) for k, a in enumerate(angles)]


class TourStyle(NamedTuple):
    """How a scripted tour looks at each room: a ring of ``count`` views at ``pitches`` (radians, + down)."""

    count: int = 6
    radius: float = 0.3  # a hexagon of 0.3 m sides: one 0.3 m step per view
    pitches: tuple[float, ...] = (0.6, -0.6)


def scripted_tour(scene: Scene, *, clearance: float = 0.3, style: TourStyle | None = TourStyle()) -> list[Pose]:
    """A path from the start pose through every room, nearest room first, looking around in each.

    Between rooms the camera faces the way it moves; in each room it walks a ring of
    outward views (``style``; None passes through the room centres without looking).
    """
    if not scene.rooms:
        raise SceneError(f"Scene '{scene.name}' is a mesh file; scripted tours exist for built-in scenes only.")
    planner = VoxelPaths(scene.free_space, clearance=clearance)
    position = scene.start_pose.position
    remaining = [np.array([*r.centre[:2], r.low[2] + CAMERA_HEIGHT]) for r in scene.rooms]
    poses: list[Pose] = []
    while remaining:
        nearest = int(np.argmin([np.linalg.norm(c - position) for c in remaining]))
        target = remaining.pop(nearest)
        if style is None:
            if np.linalg.norm(target - position) < 0.5:
                continue
            travel = planner.path(position, target)
            poses += with_headings(travel, position)
            position = travel[-1]
            continue
        ring = [p for p in look_around(target, entry=position, radius=style.radius, count=style.count,
                                       pitches=style.pitches) if planner.is_clear(p.position)]
        if not ring:
            continue
        if np.linalg.norm(ring[0].position - position) > 1e-6:
            travel = planner.path(position, ring[0].position)
            poses += with_headings(travel[:-1], position)
        poses += ring
        position = ring[-1].position
    return poses


def tour_frames(scene: Scene, *, limit: int | None = None) -> list[Pose]:
    """The camera poses of the tour's frames: the start pose, then one per step of the robot (the first ``limit``)."""
    robot = SimRobot(CollisionChecker(scene), profile=SIM_MOTION, mode=Mode.FREE_FLYING, frame_budget=1_000_000)
    return ([scene.start_pose] + [s.pose for s in robot.follow(scripted_tour(scene)).steps])[:limit]
