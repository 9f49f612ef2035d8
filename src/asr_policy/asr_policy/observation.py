"""A policy's observation from the fields of a TopoGraph message."""

from __future__ import annotations

import numpy as np

from asr_common.graph_layout import FEATURE_DIM, Feature
from asr_policy.choice import Observation


def observation(*, positions, features, edges, lengths, candidate_nodes, exploration, exploitation,
                robot_node: int, types=None, information_gain=()) -> Observation:
    """Arrays in the layout of asr_msgs/TopoGraph (features row-major N x 10); no information gain when empty."""
    positions = np.asarray(positions, float).reshape(-1, 3)
    features = np.asarray(features, float).reshape(len(positions), FEATURE_DIM)
    candidates = np.asarray(candidate_nodes, np.int64)
    frontiers = features[candidates, Feature.FRONTIERS] if len(candidates) else np.zeros(0)
    return Observation(positions, features, np.asarray(edges, np.int64).reshape(-1, 2), np.asarray(lengths, float),
                       candidates, np.asarray(exploration, float), np.asarray(exploitation, float), frontiers,
                       int(robot_node), types=None if types is None else np.asarray(types, np.int64),
                       information_gain=np.asarray(information_gain, float) if len(information_gain) else None)
