"""A policy's observation from the skeleton core's Topology (the headless path) or a TopoGraph message's fields."""

from __future__ import annotations

import numpy as np

from asr_policy.policies import Observation

FRONTIER_FEATURE = 7
FEATURE_DIM = 10


def observation(*, positions, features, edges, lengths, candidate_nodes, exploration, exploitation,
                robot_node: int) -> Observation:
    """Arrays in the layout of asr_msgs/TopoGraph (features row-major N x 10)."""
    positions = np.asarray(positions, float).reshape(-1, 3)
    features = np.asarray(features, float).reshape(len(positions), FEATURE_DIM)
    candidates = np.asarray(candidate_nodes, np.int64)
    frontiers = features[candidates, FRONTIER_FEATURE] if len(candidates) else np.zeros(0)
    return Observation(positions, features, np.asarray(edges, np.int64).reshape(-1, 2), np.asarray(lengths, float),
                       candidates, np.asarray(exploration, float), np.asarray(exploitation, float), frontiers, int(robot_node))


def from_topology(topology) -> Observation:
    """The observation of an asr_skeleton.topology.Topology."""
    return observation(positions=topology.positions, features=topology.features, edges=topology.edges,
                       lengths=topology.lengths, candidate_nodes=topology.candidate_nodes,
                       exploration=topology.candidate_exploration, exploitation=topology.candidate_exploitation,
                       robot_node=topology.robot_node)
