"""Candidate sampling, Jaccard clustering, linking into the graph, features and the BEV image."""

from __future__ import annotations

import numpy as np
import pytest

from asr_common.graph_layout import NodeType
from asr_common.map_layout import VoxelState
from asr_skeleton.bev import CHANNELS, GaussianColumns, bev_image
from asr_skeleton.candidates import (
    CandidateConfig,
    FreeGrid,
    cluster,
    direct_links,
    frontier_clusters,
    jaccard,
    link_to_skeleton,
    looking_at,
    roi_order,
    sample_candidates,
)
from asr_skeleton.features import CandidateScores, node_features
from asr_skeleton.graph import contract
from asr_skeleton.skeleton import skeletonize


def test_identical_roi_sets_merge_disjoint_ones_never_and_the_widest_is_kept() -> None:
    config = CandidateConfig(min_for_merging=0)
    sets = [np.array([1, 2, 3]), np.array([1, 2, 3, 4]), np.array([1, 2, 3]), np.array([10, 11]), np.array([20]),
            np.array([])]
    kept = cluster(sets, config=config)
    assert 1 in kept and 0 not in kept and 2 not in kept  # {1,2,3} twice merges into {1,2,3,4}, of maximal coverage
    assert 3 in kept and 4 in kept  # disjoint sets are never merged
    assert 5 not in kept  # a candidate that sees no ROI is no viewpoint


def test_few_candidates_are_not_merged() -> None:
    sets = [np.array([1, 2]), np.array([1, 2]), np.array([1, 2])]
    assert cluster(sets, config=CandidateConfig(min_for_merging=10)) == [0, 1, 2]
    assert jaccard({1, 2}, {2, 3}) == pytest.approx(1 / 3) and jaccard(set(), set()) == 0


def test_roi_candidates_lie_in_the_cone_and_look_at_their_roi() -> None:
    grid = np.stack(np.meshgrid(np.arange(0, 4, 0.3), np.arange(0, 4, 0.3), [1.05], indexing='ij'), -1).reshape(-1, 3)
    roi = np.array([[2.0, 2.0, 1.05]])
    normal = np.array([[1.0, 0.0, 0.0]])
    config = CandidateConfig(count=40, roi_candidates=5, per_roi=5)
    poses = sample_candidates(grid, roi, normal, np.array([0.3, 0.3, 1.05]), rng=np.random.default_rng(0),
                              config=config)
    assert len(poses) >= 5
    for pose in poses[:5]:
        offset = pose.position - roi[0]
        assert 0.3 <= np.linalg.norm(offset) <= 2.0 and offset @ normal[0] / np.linalg.norm(offset) >= 0.5
        towards = (roi[0] - pose.position) / np.linalg.norm(roi[0] - pose.position)
        assert pose.forward == pytest.approx(towards, abs=1e-9)
    for pose in poses[5:]:  # the rest are near the robot, but not where it stands (a turn on the spot takes no frame)
        assert 0.2 <= np.linalg.norm(pose.position - [0.3, 0.3, 1.05]) <= 0.5 + 1e-9


def _walled_room() -> tuple[np.ndarray, object]:
    free = np.zeros((20, 12, 6), dtype=bool)
    free[1:19, 1:11, 1:5] = True
    free[10, 1:9, 1:5] = False  # a wall with a gap at y 9..10
    return free, contract(skeletonize(free).voxels, origin=np.zeros(3), resolution=0.3, free=free)


def test_links_go_to_the_nearest_nodes_in_sight() -> None:
    free, graph = _walled_room()
    point = np.array([[9 * 0.3 + 0.15, 2 * 0.3 + 0.15, 2 * 0.3 + 0.15]])  # just left of the wall
    links = link_to_skeleton(point, graph, free, origin=np.zeros(3), resolution=0.3)[0]
    assert 1 <= len(links) <= CandidateConfig().candidate_links
    assert [link.length for link in links] == sorted(link.length for link in links)  # nearest first
    assert all(graph.cells[link.node][0] < 10 for link in links)  # never through the wall
    inside_wall = np.array([[10 * 0.3 + 0.15, 2 * 0.3 + 0.15, 2 * 0.3 + 0.15]])
    assert link_to_skeleton(inside_wall, graph, free, origin=np.zeros(3), resolution=0.3)[0] == []


def _centre(i: int, j: int) -> np.ndarray:
    return np.array([i * 0.3 + 0.15, j * 0.3 + 0.15, 2 * 0.3 + 0.15])


def test_the_robot_joins_straight_the_candidates_it_sees() -> None:
    free, _ = _walled_room()
    robot = _centre(3, 3)
    points = np.array([_centre(8, 5), _centre(14, 3)])  # in the robot's room; behind the wall
    seen = direct_links(robot, points, free, origin=np.zeros(3), resolution=0.3)
    assert 0 in seen and 1 not in seen
    assert direct_links(robot + [0, 0, 9.0], points, free, origin=np.zeros(3), resolution=0.3) == []  # off the grid


def test_features_are_in_the_unit_range_whatever_the_scene_size() -> None:
    types = np.array([NodeType.SKELETON, NodeType.VIEWPOINT, NodeType.VIEWPOINT, NodeType.ROBOT])
    positions = np.array([[0.0, 0, 0], [1, 1, 1], [2, 2, 1], [0.1, 0, 0]])
    directions = np.array([[0.0, 0, 0], [1, 0, 0], [0, -1, 0], [0, 0, 1]])
    scores = CandidateScores(np.array([5, 10]), np.array([100.0, 200.0]), np.array([512.0, 1024.0]), 1024)
    small = node_features(positions, types, directions, bounds=(np.zeros(3), np.full(3, 2.0)), trajectory=positions[:1],
                          scores=scores)
    large = node_features(positions * 10, types, directions, bounds=(np.zeros(3), np.full(3, 20.0)),
                          trajectory=positions[:1] * 10, scores=scores, visit_radius=5.0)
    assert np.allclose(small, large)  # scaling the scene (and the visit radius) changes nothing
    assert small.min() >= 0 and small.max() <= 1
    assert small[1, 7:].tolist() == [0.5, 100 / 1024, 0.5] and small[2, 7] == 1.0
    assert small[0, 7:].tolist() == [0.0, 0.0, 0.0] and small[0, 6] == 1 and small[1, 6] == 0
    assert small[0, 3:6].tolist() == [0.5, 0.5, 0.5] and small[2, 3:6].tolist() == [0.5, 0.0, 0.5]


def test_bev_channels_show_the_map() -> None:
    states = np.full((10, 8, 5), VoxelState.UNKNOWN, dtype=np.uint8)
    states[1:9, 1:7, 1:4] = VoxelState.FREE
    states[1:9, 1:7, 0] = VoxelState.OCCUPIED  # the floor
    frontier = np.zeros(states.shape, dtype=bool)
    frontier[8, 1:7, 1:4] = True
    gaussians = GaussianColumns(np.array([[1.0, 1.0, 0.29]]), np.array([[1.0, 0.0, 0.0]]), np.array([0.9]),
                                np.array([0.1]))
    bev = bev_image(states, frontier, voxel_origin=np.zeros(3), voxel_resolution=0.3, gaussians=gaussians,
                    trail=np.array([[1.5, 1.2, 1.0]]), size=64)
    assert bev.data.shape == (len(CHANNELS), 64, 64) and bev.channels == CHANNELS
    channel = dict(zip(CHANNELS, bev.data))

    def at(name: str, x: float, y: float) -> float:
        return float(channel[name][int((y - bev.origin[1]) / bev.resolution),
                                   int((x - bev.origin[0]) / bev.resolution)])
    assert at('known', 1.5, 1.0) > 0 and at('known', 0.1, 0.1) == 0  # the unknown border
    # floor top over the known height
    assert at('occupied', 1.5, 1.0) > 0 and at('height', 1.5, 1.0) == pytest.approx(0.3 / 1.2)
    assert at('frontier', 2.55, 1.0) > 0 and at('frontier', 1.0, 1.0) == 0
    assert at('red', 1.0, 1.0) == 1.0 and at('green', 1.0, 1.0) == 0.0 and at('low_confidence', 1.0, 1.0) > 0
    assert at('visited', 1.5, 1.2) == 1.0
    assert bev.data.min() >= 0 and bev.data.max() <= 1


def test_looking_at_has_no_roll() -> None:
    pose = looking_at(np.zeros(3), np.array([1.0, 1.0, -1.0]))
    assert pose.forward == pytest.approx(np.array([1.0, 1.0, -1.0]) / np.sqrt(3))
    assert abs(pose.rotation[:, 0][2]) < 1e-9  # the image x axis stays horizontal


def test_a_view_of_an_roi_overhead_is_pitched_no_more_than_roi_max_pitch() -> None:
    grid = np.stack(np.meshgrid(np.arange(0, 2, 0.3), np.arange(0, 2, 0.3), [1.05], indexing='ij'), -1).reshape(-1, 3)
    ceiling = np.array([[0.9, 0.9, 2.4]])
    config = CandidateConfig(count=10, roi_candidates=5, per_roi=5, cone_cos=0.0, roi_max_pitch=0.6)
    poses = sample_candidates(grid, ceiling, np.array([[0.0, 0.0, -1.0]]), np.array([0.0, 0.0, 1.05]),
                              rng=np.random.default_rng(0), config=config)
    assert len(poses) == 10
    for pose in poses:  # straight below the ROI the unclamped view would look up at 90 degrees
        assert abs(np.arcsin(pose.forward[2])) <= 0.6 + 1e-9
    up = [np.arcsin(p.forward[2]) for p in poses[:5]]
    assert max(up) == pytest.approx(0.6, abs=1e-9)  # the ROI views that would look up further stop at the limit
    unclamped = sample_candidates(grid, ceiling, np.array([[0.0, 0.0, -1.0]]), np.array([0.0, 0.0, 1.05]),
                                  rng=np.random.default_rng(0), config=config._replace(roi_max_pitch=np.pi / 2))
    assert max(np.arcsin(p.forward[2]) for p in unclamped[:5]) > 0.7  # by default, as ActiveGS, they look at it


def test_roi_kinds_take_turns_nearest_first_within_each() -> None:
    centres = np.array([[1.0, 0, 0], [2.0, 0, 0], [3.0, 0, 0], [9.0, 0, 0], [8.0, 0, 0]])
    kinds = np.array([1, 1, 1, 0, 0])  # three low-confidence ROIs near the robot, two frontiers far away
    assert roi_order(centres, np.zeros(3), kinds).tolist() == [4, 0, 3, 1, 2]
    assert roi_order(centres, np.zeros(3), None).tolist() == [0, 1, 2, 4, 3]


def test_frontier_clusters_split_pieces_by_connection_and_by_cell() -> None:
    line = np.array([[x, 0.15, 1.05] for x in np.arange(0.15, 6.0, 0.3)])  # one connected piece, 6 m long
    apart = np.array([[0.15, 3.15, 1.05], [0.45, 3.15, 1.05]])  # another piece, beside the line's first cell
    groups = frontier_clusters(np.vstack([line, apart]), resolution=0.3, cell=2.0)
    assert sorted(len(g) for g in groups) == [2, 6, 7, 7]  # cells [0, 2), [2, 4), [4, 6) m and the other piece
    assert sorted(groups, key=len)[0].tolist() == [len(line), len(line) + 1]
    assert frontier_clusters(np.zeros((0, 3)), resolution=0.3, cell=2.0) == []


def test_a_far_frontier_cluster_gets_candidates_beside_the_local_ones() -> None:
    free = np.stack(np.meshgrid(np.arange(0.15, 9, 0.3), np.arange(0.15, 3, 0.3), [1.05], indexing='ij'),
                    -1).reshape(-1, 3)
    near = np.array([[1.5, y, 1.05] for y in np.arange(0.15, 3, 0.3)])  # ten frontier ROIs beside the robot
    far = np.array([[8.55, y, 1.05] for y in (1.05, 1.35, 1.65)])  # a frontier 8 m away, facing back into the room
    rois = np.vstack([near, far])
    normals = np.tile([-1.0, 0.0, 0.0], (len(rois), 1))
    kinds = np.zeros(len(rois), np.uint8)
    robot = np.array([0.45, 1.35, 1.05])
    grid = FreeGrid(np.ones((30, 10, 1), bool), np.array([0.0, 0.0, 0.9]), 0.3)

    def near_far(config: CandidateConfig) -> int:
        poses = sample_candidates(free, rois, normals, robot, rng=np.random.default_rng(0), config=config,
                                  roi_kinds=kinds, grid=grid)
        assert len(poses) == config.count
        return sum(np.linalg.norm(p.position - far[1]) <= 2.0 for p in poses)
    assert near_far(CandidateConfig(roi_candidates=30, frontier_candidates=30, per_cluster=2)) == 2
    assert near_far(CandidateConfig(roi_candidates=30, frontier_candidates=0)) == 0  # ActiveGS's local sampling


def test_a_far_frontier_is_looked_at_from_where_it_is_seen_not_through_a_wall() -> None:
    free = np.ones((30, 10, 1), bool)
    free[22, :, 0] = False  # a wall 6.6-6.9 m along x between the robot and most of the frontier's front
    grid = FreeGrid(free, np.array([0.0, 0.0, 0.9]), 0.3)
    centres = grid.origin + (np.argwhere(free) + 0.5) * grid.resolution
    frontier = np.array([[7.65, y, 1.05] for y in (1.05, 1.35, 1.65)])  # facing back toward the robot
    robot = np.array([0.45, 1.35, 1.05])
    config = CandidateConfig(roi_candidates=0, frontier_candidates=20, per_cluster=20)

    def views(grid: FreeGrid) -> np.ndarray:
        poses = sample_candidates(centres, frontier, np.tile([-1.0, 0.0, 0.0], (3, 1)), robot, config=config,
                                  rng=np.random.default_rng(0), roi_kinds=np.zeros(3, np.uint8), grid=grid)
        return np.array([p.position for p in poses if np.linalg.norm(p.position - robot) > 1.0])
    seen = views(grid)
    assert len(seen) > 0 and np.all(seen[:, 0] > 6.9)  # only between the wall and the frontier
    door = free.copy()
    door[22, 3:6, 0] = True
    through = views(FreeGrid(door, grid.origin, grid.resolution))
    assert len(through) == 20 and np.any(through[:, 0] < 6.6)  # and through a door, from the other room
