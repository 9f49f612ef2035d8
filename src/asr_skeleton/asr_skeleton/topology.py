"""One decision step's graph: skeleton (or 2D Voronoi) graph, candidate viewpoints, features.

The ground profile plans in a wheeled robot's space instead of all free space: free voxels
up to ``height_band``'s top over a seen floor, candidates at its camera's height, ways that
keep its footing (asr_skeleton.ground).

In two halves, because the candidates' scores come from the mapping node's service in
between: ``prepare`` extracts the graph of free space and samples candidates;
``finish`` takes the scores (or None when the service failed), clusters, links the
kept candidates and the robot into the graph and computes the node features.
"""

from __future__ import annotations

import time
from enum import Enum
from typing import NamedTuple

import numpy as np
from scipy import ndimage

from asr_common.geometry import Pose
from asr_common.graph_layout import NodeType
from asr_common.ground_reach import GroundReach
from asr_common.map_layout import VoxelState
from asr_skeleton.candidates import (
    CandidateConfig,
    FreeGrid,
    cluster,
    direct_links,
    link_to_skeleton,
    robot_links,
    sample_candidates,
)
from asr_skeleton.features import CandidateScores, node_features
from asr_skeleton.graph import Graph, contract, empty_graph
from asr_skeleton.ground import Floors, GroundSpace, at_camera_height, ground_space
from asr_skeleton.skeleton import skeletonize, voronoi_layer


class GraphKind(Enum):
    SKELETON_3D = 'skeleton3d'
    VORONOI_2D = 'voronoi2d'


class Profile(Enum):
    FREE_FLYING = 'free_flying'
    GROUND = 'ground'


class TopologyConfig(NamedTuple):
    kind: GraphKind = GraphKind.SKELETON_3D
    profile: Profile = Profile.FREE_FLYING
    spacing: float = 1.0  # metres between nodes along a long branch
    height_band: tuple[float, float] = (0.3, 1.8)  # ground profile: node heights above the floor
    reach: GroundReach = GroundReach()  # ground profile: the camera poses the robot can take
    clearance: float = 1.5  # voxels from the nearest non-free voxel a candidate must keep (the robot's body)
    surface_gaussians: int = 0  # a free voxel holding this many opaque Gaussians is an obstacle (0: never)
    candidates: CandidateConfig = CandidateConfig()


class MapView(NamedTuple):
    """The map as the skeleton node sees it (from the mapping node's clouds)."""

    states: np.ndarray  # VoxelState per voxel
    frontier: np.ndarray  # bool per voxel
    origin: np.ndarray  # corner of voxel (0, 0, 0)
    resolution: float
    roi_centres: np.ndarray  # (M, 3); row k is ROI id k
    roi_normals: np.ndarray  # (M, 3)
    roi_kinds: np.ndarray | None = None  # (M,) asr_mapping.rois.RoiKind


def with_surfaces(view: MapView, means: np.ndarray, opacities: np.ndarray, *, count: int,
                  opacity: float = 0.5) -> MapView:
    """The view with every free voxel that holds ``count`` or more Gaussians of ``opacity`` or more as occupied.

    At 0.3 m a voxel that holds a thin wall's surface is often carved free by the rays
    that cross its empty part, and a path through it is blocked at the wall (on apartment
    test scenes, 13 motions per 200-frame episode stopped short); the Gaussians there
    are the wall. Planning (skeleton, candidates, links) then keeps out of such voxels.
    """
    if count <= 0 or not len(means) or not view.states.size:
        return view
    solid = np.asarray(means)[np.asarray(opacities) >= opacity]
    index = np.floor((solid - view.origin) / view.resolution).astype(np.int64)
    inside = np.all((index >= 0) & (index < np.array(view.states.shape)), axis=1)
    held = np.zeros(view.states.shape, np.int64)
    np.add.at(held, tuple(index[inside].T), 1)
    states = view.states.copy()
    states[(states == VoxelState.FREE) & (held >= count)] = VoxelState.OCCUPIED
    return view._replace(states=states)


class Prepared(NamedTuple):
    graph: Graph
    free: np.ndarray
    candidates: list[Pose]
    robot: Pose
    problems: list[str]
    graph_seconds: float  # skeleton and graph
    sampling_seconds: float  # candidate sampling
    floors: Floors | None = None  # a ground robot's: links keep its footing


class Topology(NamedTuple):
    """The graph of one decision step, ready for asr_msgs/TopoGraph."""

    positions: np.ndarray  # (N, 3)
    types: np.ndarray  # (N,) NodeType
    features: np.ndarray  # (N, 10)
    edges: np.ndarray  # (E, 2)
    lengths: np.ndarray  # (E,)
    candidate_nodes: np.ndarray  # (K,)
    candidate_poses: list[Pose]
    candidate_rois: list[np.ndarray]  # visible ROI ids of each kept candidate
    candidate_exploration: np.ndarray  # share of each kept candidate's rays ending in unexplored space
    candidate_exploitation: np.ndarray  # ActiveGS's exploitation term of each kept candidate
    candidate_information_gain: np.ndarray  # FisherRF's term of each kept candidate (empty when not asked for)
    robot_node: int
    partial: bool
    status: str  # why it is partial
    graph_seconds: float  # skeleton and graph extraction
    candidate_seconds: float  # sampling, clustering, linking and features (scoring not included)


def prepare(view: MapView, robot: Pose, *, config: TopologyConfig, rng: np.random.Generator) -> Prepared:
    """The graph of free space and the candidates to score."""
    start = time.perf_counter()
    free = view.states == VoxelState.FREE
    problems = []
    if not free.any():
        problems.append('the map has no free space yet' if view.states.size else 'the map is empty')
        return Prepared(empty_graph(), free, [], robot, problems, time.perf_counter() - start, 0.0)
    ground = None
    if config.profile is Profile.GROUND:  # the free space within reach of a floor, floors it can step between
        ground = ground_space(view.states, origin=view.origin, resolution=view.resolution, robot=robot.position,
                              reach=config.reach, top=config.height_band[1],
                              radius=config.candidates.link_clearance)
        free = ground.space
    robot_cell = np.floor((robot.position - view.origin) / view.resolution).astype(int)
    if config.kind is GraphKind.VORONOI_2D:  # the ablation: the robot's horizontal layer only
        layer = int(np.clip(robot_cell[2], 0, free.shape[2] - 1))
        voxels = voronoi_layer(free, layer).voxels
        allowed = np.zeros_like(free)
        allowed[:, :, layer] = free[:, :, layer]
        depth = ndimage.distance_transform_edt(np.pad(free, 1))[1:-1, 1:-1, 1:-1]
    else:
        skeleton = skeletonize(free)
        voxels, allowed, depth = skeleton.voxels, free, skeleton.distance
    if ground is not None:
        z = np.arange(voxels.shape[2])[None, None, :]
        voxels &= (z - ground.floors.levels) * view.resolution >= config.height_band[0]
    floors = ground.floors if ground is not None else None
    graph = contract(voxels, origin=view.origin, resolution=view.resolution, spacing=config.spacing, free=allowed,
                     floors=floors)
    if not len(graph.cells):
        problems.append('free space has no skeleton in the allowed band')
    sampling = time.perf_counter()
    centres = _candidate_places(view, robot, depth, allowed, ground, config)
    sight = view.states == VoxelState.FREE if ground is not None else allowed  # a ground robot's camera sees up too
    candidates = sample_candidates(centres, view.roi_centres, view.roi_normals, robot.position, rng=rng,
                                   config=config.candidates, roi_kinds=view.roi_kinds,
                                   grid=FreeGrid(sight, view.origin, view.resolution))
    if not candidates and allowed.any():
        problems.append('no candidate viewpoint could be placed in free space')
    return Prepared(graph, allowed, candidates, robot, problems, sampling - start, time.perf_counter() - sampling,
                    floors)


def _candidate_places(view: MapView, robot: Pose, depth: np.ndarray, allowed: np.ndarray,
                      ground: GroundSpace | None, config: TopologyConfig) -> np.ndarray:
    """Where candidates may stand: voxel centres ``clearance`` voxels clear, a ground robot's at camera height.

    A free voxel next to a wall or the floor may hold the surface at its edge: candidates
    keep a clearance, or the robot cannot reach them (the bridge checks 0.15 m). A young map
    (a few view cones) may have no voxel that clear: then any allowed voxel will do. ``depth``
    is the distance to the nearest voxel that is not allowed; a ground robot's places keep
    theirs from occupied voxels instead: its band ends 1.8 m over the floor and steps up with a
    flight's treads, a voxel a column, so on a 1 m flight only the top kept 1.5 voxels from
    the band's edge, and a robot at its foot was offered no tread to climb to.
    """
    if ground is not None:
        depth = ndimage.distance_transform_edt(view.states != VoxelState.OCCUPIED)
        allowed = ground.layer
    clear = allowed & (depth >= config.clearance)
    centres = _centres(view, clear)
    if not (np.linalg.norm(centres - robot.position, axis=1) >= config.candidates.min_move).any():
        centres = _centres(view, allowed)
    if ground is None:
        return centres
    return at_camera_height(centres, ground, origin=view.origin, resolution=view.resolution, reach=config.reach)


def _centres(view: MapView, mask: np.ndarray) -> np.ndarray:
    return view.origin + (np.argwhere(mask) + 0.5) * view.resolution


def known_bounds(view: MapView) -> tuple[np.ndarray, np.ndarray]:
    """The low and high corners of the known voxels (the unit cube for an empty map)."""
    known = np.argwhere(view.states != VoxelState.UNKNOWN)
    if not len(known):
        return np.zeros(3), np.ones(3)
    return view.origin + known.min(0) * view.resolution, view.origin + (known.max(0) + 1) * view.resolution


def _scores_of(scores: CandidateScores | None, kept: list[int]) -> CandidateScores:
    """The scores of the ``kept`` candidates (zeros for ActiveGS's terms the scorer did not give, no information
    gain unless it gave one)."""
    if scores is None:
        return CandidateScores(np.zeros(0), np.zeros(0), np.zeros(0), 1, np.zeros(0), np.zeros(0), np.zeros(0))
    count = len(scores.visible_frontiers)
    terms = [np.zeros(count) if t is None else np.asarray(t) for t in (scores.unexplored_share, scores.exploitation)]
    gain = np.zeros(0) if scores.information_gain is None else np.asarray(scores.information_gain)[kept]
    return CandidateScores(*(np.asarray(v)[kept] for v in scores[:3]), scores.pixels, *(t[kept] for t in terms), gain)


def finish(prepared: Prepared, view: MapView, scores: CandidateScores | None, roi_sets: list[np.ndarray] | None, *,
           trajectory: np.ndarray, config: TopologyConfig, failure: str = '') -> Topology:
    """Cluster the scored candidates, link them and the robot into the graph, compute the features.

    Without scores (``failure`` says why) the graph has no candidates.
    """
    start = time.perf_counter()
    problems = list(prepared.problems)
    graph = prepared.graph
    if scores is None or roi_sets is None:
        if prepared.candidates:
            problems.append(f"no candidate scores: {failure or 'the scoring failed'}")
        kept: list[int] = []
    else:
        kept = cluster(roi_sets, config=config.candidates)
    link_args = dict(origin=view.origin, resolution=view.resolution, config=config.candidates, floors=prepared.floors)
    links = link_to_skeleton(np.array([prepared.candidates[k].position for k in kept]).reshape(-1, 3), graph,
                             prepared.free, **link_args)
    reachable = [k for k, link in zip(kept, links) if link]
    stands = bool(len(trajectory)) and float(np.linalg.norm(trajectory[-1] - prepared.robot.position)) < 0.05
    robot_edges = robot_links(prepared.robot.position, graph, prepared.free,
                              open_space=view.states != VoxelState.OCCUPIED if stands else None, **link_args)
    if not robot_edges and len(graph.cells):
        problems.append('the robot pose is not connected to the graph (inside an obstacle or unknown space?)')
    count = len(graph.cells)
    positions = np.vstack([graph.positions, [prepared.candidates[k].position for k in reachable] or np.zeros((0, 3)),
                           prepared.robot.position[None]])
    types = np.array([NodeType.SKELETON] * count + [NodeType.VIEWPOINT] * len(reachable) + [NodeType.ROBOT], np.uint8)
    directions = np.zeros((len(positions), 3))
    directions[count:-1] = [prepared.candidates[k].forward for k in reachable] or np.zeros((0, 3))
    directions[-1] = prepared.robot.forward
    robot_node = len(positions) - 1
    link_by_candidate = dict(zip(kept, links))
    pairs = [(link.node, count + offset, link.length)
             for offset, k in enumerate(reachable) for link in link_by_candidate[k]]
    pairs += [(link.node, robot_node, link.length) for link in robot_edges]
    if config.candidates.direct_links and robot_edges:
        seen = direct_links(prepared.robot.position, positions[count:-1], prepared.free, origin=view.origin,
                            resolution=view.resolution, clearance=config.candidates.link_clearance,
                            floors=prepared.floors)
        pairs += [(robot_node, count + i, float(np.linalg.norm(positions[count + i] - positions[-1]))) for i in seen]
    edges = np.vstack([graph.edges, np.array([p[:2] for p in pairs], np.int64).reshape(-1, 2)])
    lengths = np.concatenate([graph.lengths, np.array([p[2] for p in pairs], float)])
    picked = _scores_of(scores, reachable)
    features = node_features(positions, types, directions, bounds=known_bounds(view), trajectory=trajectory,
                             scores=picked)
    return Topology(
        positions=positions, types=types, features=features, edges=edges.astype(np.int64),
        lengths=lengths, candidate_nodes=np.arange(count, count + len(reachable)),
        candidate_poses=[prepared.candidates[k] for k in reachable],
        candidate_rois=[roi_sets[k] for k in reachable] if roi_sets else [],
        candidate_exploration=picked.unexplored_share, candidate_exploitation=picked.exploitation,
        candidate_information_gain=picked.information_gain,
        robot_node=robot_node, partial=bool(problems), status='; '.join(problems),
        graph_seconds=prepared.graph_seconds, candidate_seconds=prepared.sampling_seconds + time.perf_counter() - start)
