"""Up the stairwell: a map of the flight, the ground profile's graph from its foot, and the simulated ground
robot following that graph's path to a viewpoint on the upper floor."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest

from asr_common.geometry import camera_pose
from asr_common.ground_reach import GroundReach
from asr_sim_bridge.sim.builtin_scenes import STOREY
from asr_skeleton.topology import Profile, TopologyConfig, finish, prepare

REACH = GroundReach()


def test_from_the_foot_of_the_stairs_a_viewpoint_upstairs_is_reachable_and_reached(stairwell) -> None:
    scene, foot, view, scorer, ground_robot = stairwell
    config = TopologyConfig(profile=Profile.GROUND, reach=REACH)
    config = config._replace(candidates=config.candidates._replace(pitch_range=(REACH.pitch_min, REACH.pitch_max)))
    prepared = prepare(view, foot, config=config, rng=np.random.default_rng(0))
    topology = finish(prepared, view, *scorer(prepared.candidates), trajectory=foot.position[None], config=config)
    graph = nx.Graph()
    graph.add_weighted_edges_from((int(a), int(b), float(w)) for (a, b), w in zip(topology.edges, topology.lengths))
    paths = nx.single_source_dijkstra_path(graph, topology.robot_node)
    upstairs = [k for k, node in enumerate(topology.candidate_nodes)
                if topology.candidate_poses[k].position[2] > STOREY + 1.0 and int(node) in paths]
    assert upstairs, 'no viewpoint on the upper floor is reachable along the graph'
    k = max(upstairs, key=lambda k: topology.candidate_poses[k].position[2])  # one well onto the upper floor
    path = paths[int(topology.candidate_nodes[k])]
    waypoints = [camera_pose(topology.positions[node], yaw=0.0) for node in path[1:-1]]
    robot = ground_robot(scene)
    robot.reset(foot)
    outcome = robot.follow([*waypoints, topology.candidate_poses[k]])
    assert outcome.reached, outcome.reason
    assert outcome.steps[-1].pose.position[2] == pytest.approx(STOREY + REACH.camera_height, abs=1e-3)


def test_from_the_foot_of_the_stairs_the_lower_treads_are_offered(stairwell) -> None:
    """A 1 m flight is three voxels wide and its treads step up about a voxel a column: a clearance from every
    voxel outside the robot's band (the next tread's floor, the band's top) left places only at the flight's top,
    so a robot at its foot was offered no next step up; a clearance from obstacles leaves the treads between."""
    scene, foot, view, _, _ = stairwell
    hole = scene.doors[0]
    config = TopologyConfig(profile=Profile.GROUND, reach=REACH)
    config = config._replace(candidates=config.candidates._replace(pitch_range=(REACH.pitch_min, REACH.pitch_max)))
    prepared = prepare(view, foot, config=config, rng=np.random.default_rng(0))
    heights = {round(float(p.position[2]), 2) for p in prepared.candidates
               if hole.low[0] <= p.position[0] <= hole.high[0] and hole.low[1] <= p.position[1] <= hole.high[1]}
    lower_half = {z for z in heights if foot.position[2] + 0.3 < z < foot.position[2] + STOREY / 2}
    assert lower_half, f'candidates on the flight stand only at heights {sorted(heights)}'
