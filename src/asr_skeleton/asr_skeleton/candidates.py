"""Candidate viewpoints (paper IV.A.2): ROI-driven sampling as ActiveGS does it, global frontier candidates,
Jaccard clustering, insertion.

Local sampling (ActiveGS): ROIs nearest the robot first; for each, free voxel centres
0.3-2.0 m from it inside the cone around its normal (cos >= 0.5), at most 5 per ROI
and 30 in all, each looking at its ROI; ``roi_max_pitch`` clamps how far such a view
pitches (by default not at all, as ActiveGS; a robot whose camera pitches less, such
as the real profile's 30 degrees, sets it so that what is scored is what is taken).

Global sampling: the frontier ROIs of the whole map, grouped into clusters (26-connected
pieces, split into ``cluster_size`` cells so that one long frontier through a house is
several); for each cluster, largest first, up to ``per_cluster`` candidates looking at
the frontier voxel nearest its centroid, at most ``frontier_candidates`` in all. They
stand in front of it within ``frontier_view_distance`` and see it along free voxels.
ActiveGS samples near the robot only; on a house that never offers the frontier in the
next room, and the skeleton graph's path cost is there to weigh a far view against a
near one. (Sampled as the local ones are, within 2 m in the frontier's normal cone, a
frontier seen through a door had no clear free voxel there: the room stayed unvisited.)

The rest of the ``count`` are free voxel centres within 0.5 m of the robot with a random
heading and pitch (the robot's camera cannot roll, so "random rotation" is a random yaw
and a pitch within the tour's +-0.6 rad).

A ground robot (``pitch_range`` set, the skeleton's ground profile) has every candidate's
pitch in its camera's range, and the places it is offered are its camera layer
(asr_skeleton.ground); the links below then also keep its footing (no step up onto a
table, none down a stairwell's edge).

Clustering: candidates by ROI coverage, largest first; one joins the first kept
candidate whose visible ROI set it resembles (Jaccard >= threshold) and is dropped,
else it is kept. Below ``min_for_merging`` candidates nothing is merged. Candidates
that see no ROI are dropped.

Insertion: each kept candidate connects to its ``candidate_links`` nearest skeleton
nodes reachable by a straight segment through free voxels (a candidate with none is
unreachable and left out), the robot to its ``robot_links`` nearest, and the robot
straight to each candidate it sees along free voxels (``direct_links``). With one link
to the nearest node only, a path often went to a node past its goal and back (on a
two_room test scene, 11 m walked for a goal 3.9 m away).
"""

from __future__ import annotations

from itertools import islice
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from asr_common.geometry import Pose, camera_pose
from asr_common.map_layout import RoiKind
from asr_skeleton.graph import Graph, line_is_free

if TYPE_CHECKING:
    from asr_skeleton.ground import Floors


class CandidateConfig(NamedTuple):
    """ActiveGS's sampling numbers and the paper's clustering threshold."""

    count: int = 100
    roi_candidates: int = 30
    per_roi: int = 5
    min_distance: float = 0.3
    max_distance: float = 2.0
    cone_cos: float = 0.5
    near_robot: float = 0.5
    frontier_candidates: int = 30  # global ones, at most, taken from the random ones' share
    per_cluster: int = 2
    frontier_view_distance: float = 3.0  # metres from a global candidate to the frontier it looks at
    cluster_size: float = 2.0  # metres: side of the cells a frontier piece is split into
    robot_links: int = 3  # skeleton nodes the robot node joins (the nearest it sees)
    candidate_links: int = 3  # skeleton nodes each candidate joins (the nearest it sees)
    direct_links: bool = True  # the robot joins each candidate it sees straight
    link_clearance: float = 0.15  # metres every link keeps from voxels that are not free (the robot's radius)
    min_move: float = 0.2  # a candidate this close to the robot is a turn on the spot, which takes no frame
    max_pitch: float = 0.6  # the random candidates' pitch range
    roi_max_pitch: float = np.pi / 2  # views of an ROI: unclamped
    pitch_range: tuple[float, float] | None = None  # a ground robot's camera (its reach): every candidate's pitch
    jaccard: float = 0.5
    min_for_merging: int = 10
    links: int = 8  # nearest skeleton nodes tried when connecting a point


def looking_at(position: np.ndarray, target: np.ndarray, *,
               pitch_range: tuple[float, float] = (-np.pi / 2, np.pi / 2)) -> Pose:
    """The camera pose at ``position`` looking at ``target`` (no roll), its pitch (positive down) within the range."""
    d = target - position
    yaw = float(np.arctan2(d[1], d[0]))
    pitch = float(np.clip(-np.arctan2(d[2], np.linalg.norm(d[:2])), *pitch_range))
    return camera_pose(position, yaw=yaw, pitch=pitch)


def _within(limit: float, config: CandidateConfig) -> tuple[float, float]:
    """The pitches from -``limit`` to ``limit`` the robot's camera can take (all of them for a free camera)."""
    if config.pitch_range is None:
        return -limit, limit
    low, high = config.pitch_range
    return float(np.clip(-limit, low, high)), float(np.clip(limit, low, high))


def roi_order(roi_centres: np.ndarray, robot: np.ndarray, kinds: np.ndarray | None) -> np.ndarray:
    """ROIs nearest the robot first; with ``kinds``, the kinds take turns (nearest first within each).

    Our mapper keeps many more low-confidence ROIs than ActiveGS's does; nearest first
    alone would spend every ROI candidate on them and none on a frontier in the next room.
    """
    distance = np.linalg.norm(roi_centres - robot, axis=1)
    if kinds is None or len(np.unique(kinds)) < 2:
        return np.argsort(distance, kind='stable')
    rank = np.empty(len(distance), dtype=np.int64)
    for kind in np.unique(kinds):
        mine = np.flatnonzero(kinds == kind)
        rank[mine[np.argsort(distance[mine], kind='stable')]] = np.arange(len(mine))
    return np.lexsort((kinds, rank))


def _placements(tree: cKDTree, free_centres: np.ndarray, target: np.ndarray, normal: np.ndarray, robot: np.ndarray,
                *, radius: float, cone_cos: float, config: CandidateConfig) -> np.ndarray:
    """Rows of the free voxel centres within ``radius`` of ``target``, in its normal's cone, away from the robot."""
    near = np.array(tree.query_ball_point(target, radius), dtype=np.int64)
    if not len(near):
        return near
    offsets = free_centres[near] - target
    distance = np.linalg.norm(offsets, axis=1)
    cosine = offsets @ normal / np.maximum(distance, 1e-9)
    away = np.linalg.norm(free_centres[near] - robot, axis=1) >= config.min_move
    return near[(distance >= config.min_distance) & (cosine >= cone_cos) & away]


def _views_of_roi(tree: cKDTree, free_centres: np.ndarray, roi: np.ndarray, normal: np.ndarray, robot: np.ndarray,
                  *, take: int, rng: np.random.Generator, config: CandidateConfig) -> list[Pose]:
    """Up to ``take`` poses at free voxel centres in the ROI's cone, away from the robot, looking at the ROI."""
    if take <= 0:
        return []
    ok = _placements(tree, free_centres, roi, normal, robot, radius=config.max_distance, cone_cos=config.cone_cos,
                     config=config)
    if not len(ok):
        return []
    picks = rng.choice(ok, size=min(take, len(ok)), replace=False)
    return [looking_at(free_centres[i], roi, pitch_range=_within(config.roi_max_pitch, config)) for i in picks]


def frontier_clusters(centres: np.ndarray, *, resolution: float, cell: float) -> list[np.ndarray]:
    """Groups of frontier ROI rows: 26-connected pieces split into ``cell``-metre cells, largest first."""
    if not len(centres):
        return []
    index = np.floor(centres / resolution).astype(np.int64)
    low = index.min(0)
    grid = np.zeros(index.max(0) - low + 1, dtype=bool)
    grid[tuple((index - low).T)] = True
    pieces, _ = ndimage.label(grid, structure=np.ones((3, 3, 3), dtype=bool))
    piece = pieces[tuple((index - low).T)]
    cells = np.floor(centres / cell).astype(np.int64)
    _, group = np.unique(np.column_stack([piece, cells]), axis=0, return_inverse=True)
    groups = [np.flatnonzero(group.reshape(-1) == g) for g in range(group.max() + 1)]
    return sorted(groups, key=lambda rows: (-len(rows), int(rows[0])))


class FreeGrid(NamedTuple):
    """The map's free voxels: where a view can see along."""

    free: np.ndarray  # bool (nx, ny, nz)
    origin: np.ndarray  # world position of voxel (0, 0, 0)'s corner
    resolution: float

    def cells(self, points: np.ndarray) -> np.ndarray:
        """Voxel coordinates of world points, voxel centres at integers."""
        return (np.asarray(points) - self.origin) / self.resolution - 0.5


def _frontier_views(tree: cKDTree, free_centres: np.ndarray, target: np.ndarray, normal: np.ndarray,
                    robot: np.ndarray, *, grid: FreeGrid, take: int, rng: np.random.Generator,
                    config: CandidateConfig) -> list[Pose]:
    """Up to ``take`` poses at free voxel centres in front of a frontier voxel that see it along free voxels."""
    if take <= 0:
        return []
    ok = _placements(tree, free_centres, target, normal, robot, radius=config.frontier_view_distance, cone_cos=0.0,
                     config=config)  # anywhere on its free side, not behind it
    if not len(ok):
        return []
    picks: list[int] = []
    end = grid.cells(target)
    for i in rng.permutation(ok):
        if line_is_free(grid.free, grid.cells(free_centres[i]), end):
            picks.append(int(i))
            if len(picks) == take:
                break
    return [looking_at(free_centres[i], target, pitch_range=_within(config.roi_max_pitch, config)) for i in picks]


def _global_frontier_views(tree: cKDTree, free_centres: np.ndarray, roi_centres: np.ndarray, roi_normals: np.ndarray,
                           frontier: np.ndarray, robot: np.ndarray, *, grid: FreeGrid, rng: np.random.Generator,
                           config: CandidateConfig) -> list[Pose]:
    """Candidates for the frontier clusters beyond the local candidates' reach, largest cluster first."""
    poses: list[Pose] = []
    rows = np.flatnonzero(frontier)
    for members in frontier_clusters(roi_centres[rows], resolution=grid.resolution, cell=config.cluster_size):
        if len(poses) >= config.frontier_candidates:
            break
        points = roi_centres[rows[members]]
        if np.linalg.norm(points.mean(0) - robot) <= config.max_distance:
            continue  # the local candidates look at it
        nearest = rows[members[np.argmin(np.linalg.norm(points - points.mean(0), axis=1))]]
        take = min(config.per_cluster, config.frontier_candidates - len(poses))
        poses += _frontier_views(tree, free_centres, roi_centres[nearest], roi_normals[nearest], robot, grid=grid,
                                 take=take, rng=rng, config=config)
    return poses


def sample_candidates(free_centres: np.ndarray, roi_centres: np.ndarray, roi_normals: np.ndarray, robot: np.ndarray, *,
                      rng: np.random.Generator, config: CandidateConfig = CandidateConfig(),
                      roi_kinds: np.ndarray | None = None, grid: FreeGrid | None = None) -> list[Pose]:
    """Candidate camera poses: local ROI-driven ones, then global frontier ones, then random ones near the robot.

    All come from ``free_centres``: the random ones within ``near_robot`` of the robot,
    or, when none lies that near, within ``max_distance``. Global ones need ``roi_kinds``
    and the ``grid`` they see along.
    """
    poses: list[Pose] = []
    if len(free_centres) and len(roi_centres):
        tree = cKDTree(free_centres)
        for roi in roi_order(roi_centres, robot, roi_kinds):
            if len(poses) >= config.roi_candidates:
                break
            poses += _views_of_roi(tree, free_centres, roi_centres[roi], roi_normals[roi], robot,
                                   take=min(config.per_roi, config.roi_candidates - len(poses)), rng=rng,
                                   config=config)
        if roi_kinds is not None and grid is not None and config.frontier_candidates > 0:
            poses += _global_frontier_views(tree, free_centres, roi_centres, roi_normals,
                                            np.asarray(roi_kinds) == RoiKind.FRONTIER, robot, grid=grid,
                                            rng=rng, config=config)
    pool = free_centres
    distance = np.linalg.norm(pool - robot, axis=1) if len(pool) else np.zeros(0)
    away = distance >= config.min_move
    around = pool[(distance <= config.near_robot) & away]
    if not len(around):  # nothing clear right around the robot: clear places as far as ROI candidates go
        around = pool[(distance <= config.max_distance) & away]
    pitches = _within(config.max_pitch, config)
    while len(around) and len(poses) < config.count:
        position = around[rng.integers(len(around))]
        poses.append(camera_pose(position, yaw=float(rng.uniform(-np.pi, np.pi)), pitch=float(rng.uniform(*pitches))))
    return poses


def jaccard(a: set[int], b: set[int]) -> float:
    """|A n B| / |A u B| of two ROI id sets (0 for two empty sets)."""
    union = len(a | b)
    return len(a & b) / union if union else 0.0


def cluster(roi_sets: list[np.ndarray], *, config: CandidateConfig = CandidateConfig()) -> list[int]:
    """Indices of the candidates kept: one per group of similar ROI sets, the one of maximal coverage."""
    sets = [set(np.asarray(ids).tolist()) for ids in roi_sets]
    seeing = [i for i, ids in enumerate(sets) if ids]
    if len(seeing) <= config.min_for_merging:
        return seeing
    kept: list[int] = []
    for i in sorted(seeing, key=lambda i: (-len(sets[i]), i)):
        if all(jaccard(sets[i], sets[k]) < config.jaccard for k in kept):
            kept.append(i)
    return sorted(kept)


class Link(NamedTuple):
    """Where a point joins the skeleton: the node, and the straight segment's length (-1: it cannot)."""

    node: int
    length: float


def _voxels_clear(clearance: float, resolution: float) -> float:
    """A clearance in metres as voxels, a hair under so that a voxel centre's own voxel holds a half-voxel one."""
    return max(clearance / resolution - 1e-6, 0.0)


def _links_in_sight(point: np.ndarray, tree: cKDTree, graph: Graph, free: np.ndarray, *, origin: np.ndarray,
                    resolution: float, nearest: int, clearance: float, floors: Floors | None = None):
    """Links from ``point`` to those of its ``nearest`` skeleton nodes it sees along free voxels, nearest first."""
    distances, nodes = tree.query(point, k=min(nearest, len(graph.cells)))
    cell = (point - origin) / resolution - 0.5
    if not np.all((np.round(cell) >= 0) & (np.round(cell) < np.array(free.shape))):
        return
    for distance, node in zip(np.atleast_1d(distances), np.atleast_1d(nodes)):
        if line_is_free(free, cell, graph.cells[node].astype(float), clearance=_voxels_clear(clearance, resolution),
                        floors=floors):
            yield Link(int(node), float(distance))


def link_to_skeleton(points: np.ndarray, graph: Graph, free: np.ndarray, *, origin: np.ndarray, resolution: float,
                     config: CandidateConfig = CandidateConfig(), floors: Floors | None = None) -> list[list[Link]]:
    """For each point, its ``candidate_links`` nearest skeleton nodes it sees along free voxels (none: unreachable);
    with ``floors``, ones a ground robot also keeps its footing to."""
    if not len(graph.cells):
        return [[] for _ in points]
    tree = cKDTree(graph.positions)
    grid = dict(origin=origin, resolution=resolution, nearest=config.links, clearance=config.link_clearance,
                floors=floors)
    return [list(islice(_links_in_sight(point, tree, graph, free, **grid), config.candidate_links)) for point in points]


def direct_links(robot: np.ndarray, points: np.ndarray, free: np.ndarray, *, origin: np.ndarray,
                 resolution: float, clearance: float = 0.0, floors: Floors | None = None) -> list[int]:
    """The indices of the ``points`` the robot sees along free voxels: straight ways that need no skeleton node."""
    start = (robot - origin) / resolution - 0.5
    if not np.all((np.round(start) >= 0) & (np.round(start) < np.array(free.shape))):
        return []
    passable = free.copy()
    passable[tuple(np.round(start).astype(int))] = True  # the robot stands there
    cells = (points - origin) / resolution - 0.5
    clear = _voxels_clear(clearance, resolution)
    return [i for i, cell in enumerate(cells) if line_is_free(passable, start, cell, clearance=clear, floors=floors)]


def robot_links(point: np.ndarray, graph: Graph, free: np.ndarray, *, origin: np.ndarray, resolution: float,
                config: CandidateConfig = CandidateConfig(), open_space: np.ndarray | None = None,
                floors: Floors | None = None) -> list[Link]:
    """Up to ``robot_links`` skeleton nodes the robot sees, nearest first: the ways it can set off.

    More than one, because the voxel map cannot tell whether the robot's body fits
    along a segment; when the first way is blocked the loop takes another.

    ``open_space`` (the voxels that are not occupied) is for a robot known to stand at
    ``point`` (the bridge took it there) where the map disagrees: a wall's surface in its
    voxel and the next, voxels no ray has crossed. With no way through free voxels, the
    ways may then pass unknown ones, and failing that go straight to the nearest node
    inside the grid; the bridge checks every step, and the loop avoids a way found blocked.
    """
    if not len(graph.cells):
        return []
    cell = tuple(np.floor((point - origin) / resolution).astype(int))
    inside = all(0 <= c < n for c, n in zip(cell, free.shape))
    tree = cKDTree(graph.positions)
    for passable in (free, open_space):
        if passable is None:
            continue
        if inside and not passable[cell]:
            passable = passable.copy()  # the robot stands there: its voxel is passable even if a surface lies in it
            passable[cell] = True
        links = _links_in_sight(point, tree, graph, passable, origin=origin, resolution=resolution,
                                nearest=config.links, clearance=config.link_clearance, floors=floors)
        ways = list(islice(links, config.robot_links))
        if ways:
            return ways
    if open_space is None or not inside:
        return []
    distance, node = tree.query(point)
    return [Link(int(node), float(distance))]
