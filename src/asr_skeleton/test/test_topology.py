"""A decision step's graph from a real map (bridge frames, mapping core, scoring core), and its partial cases."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from asr_common.geometry import camera_pose
from asr_common.graph_layout import NodeType
from asr_common.map_layout import VoxelState
from asr_skeleton.topology import GraphKind, MapView, Profile, TopologyConfig, finish, prepare, with_surfaces


@pytest.mark.parametrize('kind', list(GraphKind))
def test_a_mapped_room_gives_a_connected_graph_with_candidates(mapped, kind: GraphKind) -> None:
    scene, view, scorer = mapped
    config = TopologyConfig(kind=kind)
    robot = camera_pose(scene.start_pose.position, yaw=0.0)
    prepared = prepare(view, robot, config=config, rng=np.random.default_rng(0))
    assert len(prepared.candidates) == config.candidates.count
    scores, rois = scorer(prepared.candidates)
    topology = finish(prepared, view, scores, rois, trajectory=robot.position[None], config=config)
    assert not topology.partial, topology.status
    assert len(topology.candidate_nodes) > 0 and topology.types[topology.robot_node] == NodeType.ROBOT
    assert np.all(topology.types[topology.candidate_nodes] == NodeType.VIEWPOINT)
    assert len(topology.candidate_nodes) < config.candidates.count  # clustering merged some
    reached = {topology.robot_node}
    for _ in range(len(topology.positions)):
        for a, b in topology.edges:
            if a in reached or b in reached:
                reached |= {int(a), int(b)}
    if kind is GraphKind.SKELETON_3D:  # one free-space component seen: every node is reachable from the robot
        assert reached == set(range(len(topology.positions)))
    else:  # a horizontal layer may split what is one component in 3D
        assert reached & set(topology.candidate_nodes.tolist())
    candidates = set(topology.candidate_nodes.tolist())
    direct = [(e, length) for e, length in zip(topology.edges.tolist(), topology.lengths)
              if topology.robot_node in e and candidates & set(e)]
    assert direct  # the robot joins the candidates it sees straight, not only through skeleton nodes
    for (a, b), length in direct:
        assert length == pytest.approx(np.linalg.norm(topology.positions[a] - topology.positions[b]))
    assert topology.features.shape == (len(topology.positions), 10)
    assert topology.features.min() >= 0 and topology.features.max() <= 1
    assert topology.features[topology.robot_node, 6] == 1  # visited
    assert len(topology.candidate_exploration) == len(topology.candidate_nodes) == len(topology.candidate_exploitation)
    assert 0 <= topology.candidate_exploration.min() and topology.candidate_exploration.max() <= 1
    if kind is GraphKind.VORONOI_2D:
        skeleton = topology.positions[topology.types == NodeType.SKELETON]
        assert np.ptp(skeleton[:, 2]) == 0  # one horizontal layer


def test_partial_graphs_say_why(mapped) -> None:
    scene, view, scorer = mapped
    config = TopologyConfig()
    robot = camera_pose(scene.start_pose.position, yaw=0.0)
    prepared = prepare(view, robot, config=config, rng=np.random.default_rng(0))
    down = finish(prepared, view, None, None, trajectory=np.zeros((0, 3)), config=config, failure='the service is down')
    assert down.partial and 'no candidate scores: the service is down' in down.status and len(down.candidate_nodes) == 0
    assert len(down.positions) > 1  # the skeleton is still there
    wall = view.origin + (np.argwhere(view.states == VoxelState.OCCUPIED)[0] + 0.5) * view.resolution
    outside = np.array([-5.0, -5.0, 1.2])
    for position in (wall, outside):  # inside an obstacle, and beyond the map
        robot_there = camera_pose(position, yaw=0.0)
        lost = finish(prepare(view, robot_there, config=config, rng=np.random.default_rng(0)), view, *scorer([]),
                      trajectory=np.zeros((0, 3)), config=config)
        assert lost.partial and 'robot pose is not connected' in lost.status
    # Where the trajectory ends, the bridge took the robot: the map's disagreement does not cut it off.
    there = finish(prepare(view, camera_pose(wall, yaw=0.0), config=config, rng=np.random.default_rng(0)), view,
                   *scorer([]), trajectory=wall[None], config=config)
    assert 'robot pose is not connected' not in there.status
    assert np.any(there.edges == there.robot_node)
    for states, phrase in ((np.zeros((0, 0, 0), np.uint8), 'the map is empty'),
                           (np.full((4, 4, 4), VoxelState.OCCUPIED, np.uint8), 'no free space')):
        empty = view._replace(states=states, frontier=np.zeros(states.shape, bool))
        prepared = prepare(empty, robot, config=config, rng=np.random.default_rng(0))
        topology = finish(prepared, empty, None, None, trajectory=np.zeros((0, 3)), config=config)
        assert topology.partial and phrase in topology.status and len(topology.positions) == 1  # the robot only


def test_the_ground_profile_keeps_nodes_in_its_height_band(mapped) -> None:
    scene, view, scorer = mapped
    config = TopologyConfig(profile=Profile.GROUND, height_band=(0.9, 1.5))
    robot = camera_pose(scene.start_pose.position, yaw=0.0)
    prepared = prepare(view, robot, config=config, rng=np.random.default_rng(0))
    heights = prepared.graph.positions[:, 2] - scene.rooms[0].low[2]
    assert len(heights) and np.all((heights >= 0.9 - 0.15) & (heights <= 1.5 + 0.15 + 0.3))


def test_roi_candidates_keep_clear_of_walls_floor_and_unknown_space(mapped) -> None:
    scene, view, _ = mapped
    config = TopologyConfig()
    prepared = prepare(view, camera_pose(scene.start_pose.position, yaw=0.0), config=config,
                       rng=np.random.default_rng(0))
    free = view.states == VoxelState.FREE
    depth = ndimage.distance_transform_edt(np.pad(free, 1))[1:-1, 1:-1, 1:-1]
    roi_driven = prepared.candidates[:config.candidates.roi_candidates]
    cells = np.floor((np.array([c.position for c in roi_driven]) - view.origin) / view.resolution).astype(int)
    assert np.all(depth[tuple(cells.T)] >= config.clearance)  # not next to any voxel that is not free


def test_free_voxels_that_hold_the_gaussians_surface_are_obstacles_for_planning() -> None:
    states = np.full((4, 3, 1), VoxelState.FREE, np.uint8)
    states[3, 0, 0] = VoxelState.UNKNOWN
    view = MapView(states, np.zeros(states.shape, bool), np.zeros(3), 0.3, np.zeros((0, 3)), np.zeros((0, 3)))
    wall = np.array([[0.4, 0.1, 0.1], [0.5, 0.2, 0.2], [0.4, 0.4, 0.1], [1.0, 0.1, 0.1], [1.0, 0.2, 0.1]])
    opacity = np.array([0.9, 0.8, 0.9, 0.9, 0.9])
    planning = with_surfaces(view, wall, opacity, count=2)
    assert np.argwhere(planning.states != states).tolist() == [[1, 0, 0]]  # two opaque ones in voxel (1, 0, 0)
    assert planning.states[1, 0, 0] == VoxelState.OCCUPIED and planning.states[3, 0, 0] == VoxelState.UNKNOWN
    faint = with_surfaces(view, wall, np.array([0.9, 0.3, 0.9, 0.9, 0.9]), count=2)
    assert np.array_equal(faint.states, states)  # one opaque Gaussian is not a surface; unknown stays unknown
    assert with_surfaces(view, wall, opacity, count=0) is view
