"""The twin's Nav2: a base goal becomes a path on the floor's free space that the simulated base follows.

Like Nav2's planner on a costmap, it plans in 2D on the cells where the whole base fits (the
ground robot's column from a step above the floor to the camera, with its clearance), by
Dijkstra over eight neighbours, and thins the path to waypoints in line of sight. Where it
cannot plan it fails with Nav2's planner error codes (nav2_msgs ComputePathToPose, Jazzy); a
motion the simulator stops fails with the controller's (FollowPath).
"""

from __future__ import annotations

from enum import IntEnum
from typing import NamedTuple

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from asr_common.camera_mount import Mount, base_in_map, camera_in_map
from asr_common.geometry import Pose, camera_pose, yaw_pitch
from asr_sim_bridge.sim.episode import SimRobot

CELL = 0.1  # metres per costmap cell
ON_THE_SPOT = 0.01  # metres from the robot within which a goal only turns it
_NEIGHBOURS = [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)]


class NavError(IntEnum):
    """Nav2's error codes that the twin gives (ComputePathToPose and FollowPath of Jazzy's nav2_msgs)."""

    NONE = 0
    FAILED_TO_MAKE_PROGRESS = 105
    GOAL_OUTSIDE_MAP = 204
    START_OCCUPIED = 205
    GOAL_OCCUPIED = 206
    NO_VALID_PATH = 208


class Route(NamedTuple):
    """Camera waypoints to the goal and the base's planned path, or the error and why."""

    waypoints: list[Pose]
    base_path: list[np.ndarray]
    error: NavError = NavError.NONE
    message: str = ''


class Costmap:
    """Cells of the floor where the base fits (``free``, x by y), at the camera's height over the floor."""

    def __init__(self, free: np.ndarray, *, origin: np.ndarray, height: float) -> None:
        self.free = np.asarray(free, bool)
        self.shape = self.free.shape
        self.origin = np.asarray(origin, float)
        self.height = height
        self._graph = self._neighbour_graph()

    def centre(self, cells: np.ndarray) -> np.ndarray:
        xy = self.origin + (np.atleast_2d(cells) + 0.5) * CELL
        return np.column_stack([xy, np.full(len(xy), self.height)])

    def cell(self, point: np.ndarray) -> tuple[int, int] | None:
        ij = np.floor((np.asarray(point[:2]) - self.origin) / CELL).astype(int)
        return (int(ij[0]), int(ij[1])) if np.all((ij >= 0) & (ij < self.shape)) else None

    def _neighbour_graph(self):
        n = self.free.size
        index = np.arange(n).reshape(self.shape)
        rows, cols, weights = [], [], []
        for di, dj in _NEIGHBOURS:
            a = index[max(0, -di):self.shape[0] - max(0, di), max(0, -dj):self.shape[1] - max(0, dj)]
            b = index[max(0, di):self.shape[0] + min(0, di) or None, max(0, dj):self.shape[1] + min(0, dj) or None]
            ok = self.free.flat[a.ravel()] & self.free.flat[b.ravel()]
            rows.append(a.ravel()[ok])
            cols.append(b.ravel()[ok])
            weights.append(np.full(ok.sum(), np.hypot(di, dj) * CELL))
        return coo_matrix((np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))),
                          shape=(n, n)).tocsr()

    def path(self, start: tuple[int, int], goal: tuple[int, int]) -> list[tuple[int, int]]:
        """Cells from ``start`` to ``goal`` ([] when no path joins them)."""
        source, target = np.ravel_multi_index(start, self.shape), np.ravel_multi_index(goal, self.shape)
        _, predecessors = dijkstra(self._graph, indices=source, return_predecessors=True)
        if source != target and predecessors[target] < 0:
            return []
        chain = [int(target)]
        while chain[-1] != source:
            chain.append(int(predecessors[chain[-1]]))
        return [tuple(int(v) for v in np.unravel_index(c, self.shape)) for c in chain[::-1]]


def costmap_of(robot: SimRobot, *, floor_z: float = 0.0) -> Costmap:
    """The costmap of a simulated ground robot's scene: the cells where its collision checker lets it stand."""
    low, high = robot.checker.scene.bounds
    origin = np.asarray(low[:2], float)
    shape = tuple(int(n) for n in np.ceil((np.asarray(high[:2]) - origin) / CELL))
    height = floor_z + robot.reach.camera_height
    cells = np.argwhere(np.ones(shape, bool))
    xy = origin + (cells + 0.5) * CELL
    free = robot.checker.free(np.column_stack([xy, np.full(len(xy), height)])).reshape(shape)
    return Costmap(free, origin=origin, height=height)


class Navigator:
    """Plans base goals for a simulated ground robot that carries its camera on ``mount``."""

    def __init__(self, robot: SimRobot, *, mount: Mount, costmap: Costmap | None = None) -> None:
        self.robot = robot
        self.mount = mount
        self.costmap = costmap_of(robot) if costmap is None else costmap

    def route(self, base_goal: Pose) -> Route:
        """The camera's waypoints from where the robot is to where the mount puts it at ``base_goal``."""
        goal = camera_in_map(base_goal, self.mount)
        if np.linalg.norm(goal.position - self.robot.pose.position) < ON_THE_SPOT:  # a turn on the spot
            goal = Pose(goal.rotation, self.robot.pose.position.copy())
        costmap = self.costmap
        start_cell, goal_cell = costmap.cell(self.robot.pose.position), costmap.cell(goal.position)
        if goal_cell is None:
            return Route([], [], NavError.GOAL_OUTSIDE_MAP, f'the goal {_xy(goal)} lies outside the map')
        if not costmap.free[goal_cell]:
            return Route([], [], NavError.GOAL_OCCUPIED, f'the goal {_xy(goal)} is in an obstacle')
        if start_cell is None or not costmap.free[start_cell]:
            start_cell = self._nearest_free(start_cell)
            if start_cell is None:
                return Route([], [], NavError.START_OCCUPIED, 'the robot stands in an obstacle')
        cells = costmap.path(start_cell, goal_cell)
        if not cells:
            return Route([], [], NavError.NO_VALID_PATH, f'no path reaches the goal {_xy(goal)}')
        between = list(costmap.centre(np.array(cells[1:-1]))) if len(cells) > 2 else []
        points = self._thinned([self.robot.pose.position, *between, goal.position])
        waypoints = [*_facing(points[:-1], self.robot.pose.position, pitch=yaw_pitch(goal)[1]), goal]
        bases = [base_in_map(pose, self.mount).position for pose in [self.robot.pose, *waypoints]]
        return Route(waypoints, [np.array([b[0], b[1], 0.0]) for b in bases])

    def _nearest_free(self, cell: tuple[int, int] | None) -> tuple[int, int] | None:
        free = np.argwhere(self.costmap.free)
        if not len(free):
            return None
        here = self.costmap.cell(self.robot.pose.position) if cell is None else cell
        here = np.zeros(2) if here is None else np.asarray(here)
        return tuple(int(v) for v in free[np.argmin(np.linalg.norm(free - here, axis=1))])

    def _thinned(self, points: list[np.ndarray]) -> list[np.ndarray]:
        """Keep a point where the straight move from the last kept one would leave the base's free space."""
        height = self.costmap.height
        points = [np.array([p[0], p[1], height]) for p in points]
        kept = [points[0]]
        for k in range(1, len(points)):
            if k == len(points) - 1 or not self.robot.checker.move_is_free(kept[-1], points[k + 1]):
                kept.append(points[k])
        return kept[1:]


def _facing(points: list[np.ndarray], start: np.ndarray, *, pitch: float) -> list[Pose]:
    poses, previous = [], start
    for point in points:
        direction = point - previous
        yaw = float(np.arctan2(direction[1], direction[0])) if np.linalg.norm(direction[:2]) > 1e-6 else 0.0
        poses.append(camera_pose(point, yaw=yaw, pitch=pitch))
        previous = point
    return poses


def _xy(pose: Pose) -> list[float]:
    return np.round(pose.position[:2], 2).tolist()
