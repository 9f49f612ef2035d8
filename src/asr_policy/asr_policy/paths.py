"""Shortest paths on the decision graph (Dijkstra over edge lengths in metres)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra


class Reach(NamedTuple):
    """Distances (inf: unreachable) and predecessors from one node to every node."""

    source: int
    distances: np.ndarray
    predecessors: np.ndarray


def reach_from(source: int, count: int, edges: np.ndarray, lengths: np.ndarray) -> Reach:
    """Dijkstra from ``source`` over an undirected graph of ``count`` nodes."""
    edges = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    lengths = np.asarray(lengths, dtype=float)
    # Zero-length edges would vanish from a sparse matrix; a tiny length keeps them.
    weights = np.maximum(lengths, 1e-9)
    graph = coo_matrix((np.concatenate([weights, weights]), (np.concatenate([edges[:, 0], edges[:, 1]]),
                                                             np.concatenate([edges[:, 1], edges[:, 0]]))),
                       shape=(count, count)).tocsr()
    distances, predecessors = dijkstra(graph, indices=source, return_predecessors=True)
    return Reach(source, distances, predecessors)


def path_to(reach: Reach, target: int) -> list[int]:
    """Node ids from the source to ``target`` (empty when unreachable)."""
    if not np.isfinite(reach.distances[target]):
        return []
    nodes = [target]
    while nodes[-1] != reach.source:
        nodes.append(int(reach.predecessors[nodes[-1]]))
    return nodes[::-1]
