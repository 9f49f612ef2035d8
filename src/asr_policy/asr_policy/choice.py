"""What every policy shares: the observation of one decision step, the choice it makes, and its interface."""

from __future__ import annotations

from typing import NamedTuple, Protocol

import numpy as np

from asr_policy.paths import reach_from


class Observation(NamedTuple):
    """What a policy sees of one decision step (the graph message's content)."""

    positions: np.ndarray  # (N, 3)
    features: np.ndarray  # (N, 10)
    edges: np.ndarray  # (E, 2)
    lengths: np.ndarray  # (E,)
    candidate_nodes: np.ndarray  # (K,)
    exploration: np.ndarray  # (K,) share of the candidate's rays ending in unexplored space
    exploitation: np.ndarray  # (K,) mean (1 - confidence) x depth / d_max
    visible_frontiers: np.ndarray  # (K,) normalised frontier counts (feature 7 of the candidate nodes)
    robot_node: int
    bev: np.ndarray | None = None  # (C, H, W) bird's-eye view of the same step, when it came with the graph
    types: np.ndarray | None = None  # (N,) NodeType of each node, for policies that tell node kinds apart
    information_gain: np.ndarray | None = None  # (K,) FisherRF's, when the skeleton asked the scoring for it


class Choice(NamedTuple):
    """The chosen candidate (-1: none reachable), its node, path length and every candidate's score."""

    candidate: int
    node: int
    path_length: float
    scores: np.ndarray  # (K,), -inf for unreachable candidates


class Policy(Protocol):
    name: str

    def choose(self, observation: Observation, *, rng: np.random.Generator) -> Choice: ...


def reachable_lengths(observation: Observation) -> np.ndarray:
    """Each candidate's path length from the robot along the graph (inf where it cannot be reached)."""
    reach = reach_from(observation.robot_node, len(observation.positions), observation.edges, observation.lengths)
    return reach.distances[observation.candidate_nodes]


def pick(observation: Observation, scores: np.ndarray, lengths: np.ndarray) -> Choice:
    """The best-scoring candidate, or none (-1) when no score is finite."""
    if not np.isfinite(scores).any():
        return Choice(-1, -1, float('nan'), scores)
    best = int(np.argmax(scores))
    return Choice(best, int(observation.candidate_nodes[best]), float(lengths[best]), scores)
