"""What a TopoGraph must hold before a policy sees it, checked once, with the first problem in one sentence.

The policy reshapes the graph's flat arrays (features N x 10, edges from two index
lists) and walks its edges; a graph whose arrays disagree, whose indices point past its
nodes or whose numbers are not finite would otherwise fail deep inside a policy or send
the robot a NaN goal. A graph with no nodes is valid (the skeleton's partial answer).
"""

from __future__ import annotations

import numpy as np
from asr_msgs.msg import TopoGraph

from asr_common.graph_layout import FEATURE_DIM, NodeType


class GraphError(ValueError):
    """A graph the policy cannot decide on; the message says why in one sentence."""


def _finite(name: str, values) -> None:
    if not np.all(np.isfinite(np.asarray(values, dtype=float))):
        raise GraphError(f'its {name} hold NaN or infinite values')


def _indices(name: str, values, count: int) -> None:
    values = np.asarray(values, dtype=np.int64)
    if len(values) and (values.min() < 0 or values.max() >= count):
        raise GraphError(f'its {name} point past its {count} nodes')


def _lengths(graph: TopoGraph) -> None:
    nodes = len(graph.node_positions)
    if len(graph.node_types) not in (0, nodes):  # types are optional: the policies that need them say so
        raise GraphError(f'it has {nodes} node positions but {len(graph.node_types)} node types')
    if len(graph.node_features) != nodes * FEATURE_DIM:
        raise GraphError(f'its {len(graph.node_features)} node features are not {nodes} nodes x {FEATURE_DIM}')
    edges = {len(graph.edge_sources), len(graph.edge_targets), len(graph.edge_lengths)}
    if len(edges) > 1:
        raise GraphError(f'its edge sources, targets and lengths differ in number ({sorted(edges)})')
    candidates = {len(graph.candidate_nodes), len(graph.candidate_poses), len(graph.candidate_exploration),
                  len(graph.candidate_exploitation)}
    if len(graph.candidate_information_gain) not in (0, len(graph.candidate_nodes)):
        candidates.add(len(graph.candidate_information_gain))
    if len(candidates) > 1:
        raise GraphError(f'its candidate nodes, poses and scores differ in number ({sorted(candidates)})')


def check_graph(graph: TopoGraph) -> None:
    """Raise GraphError if ``graph``'s arrays disagree, point past its nodes or hold non-finite numbers."""
    _lengths(graph)
    nodes = len(graph.node_positions)
    if not nodes:
        return
    _finite('node positions', [(p.x, p.y, p.z) for p in graph.node_positions])
    _finite('node features', graph.node_features)
    if not set(np.asarray(graph.node_types, dtype=int).tolist()) <= {int(t) for t in NodeType}:
        raise GraphError('its node types are not skeleton, viewpoint or robot')
    _indices('edges', [*graph.edge_sources, *graph.edge_targets], nodes)
    _finite('edge lengths', graph.edge_lengths)
    if len(graph.edge_lengths) and min(graph.edge_lengths) < 0:
        raise GraphError('its edge lengths are negative')
    _indices('candidate nodes', graph.candidate_nodes, nodes)
    _indices('robot node', [graph.robot_node], nodes)
    _finite('candidate scores', [*graph.candidate_exploration, *graph.candidate_exploitation,
                                 *graph.candidate_information_gain])
    poses = [(p.position.x, p.position.y, p.position.z, p.orientation.x, p.orientation.y, p.orientation.z,
              p.orientation.w) for p in graph.candidate_poses]
    _finite('candidate poses', poses)
    if poses and np.min(np.linalg.norm(np.asarray(poses)[:, 3:], axis=1)) < 1e-6:
        raise GraphError('a candidate pose has no orientation (a zero quaternion)')
