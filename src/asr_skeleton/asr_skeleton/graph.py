"""From skeleton voxels to a compact graph: junctions, endpoints and nodes spaced along long branches.

Skeleton voxels are linked under the 26-neighbourhood. Voxels with one or no
neighbour are endpoints; every voxel with three or more is a junction node of its own;
every chain of two-neighbour voxels between them becomes edges, with a node every
``spacing`` metres along it and edge lengths the chain's length in metres. A closed loop
with no junction gets a node of its own.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import networkx as nx
import numpy as np
from scipy import ndimage

from asr_skeleton.skeleton import NEIGHBOURS_26

if TYPE_CHECKING:
    from asr_skeleton.ground import Floors

_CUBE = np.ones((3, 3, 3), dtype=bool)


class Graph(NamedTuple):
    """Nodes (voxel index and position) and undirected edges with lengths in metres."""

    cells: np.ndarray  # (N, 3) int voxel index of each node
    positions: np.ndarray  # (N, 3) metres
    edges: np.ndarray  # (E, 2) int, i < j
    lengths: np.ndarray  # (E,) metres


def empty_graph() -> Graph:
    return Graph(np.zeros((0, 3), np.int64), np.zeros((0, 3)), np.zeros((0, 2), np.int64), np.zeros(0))


class _Voxels:
    """Skeleton voxels with their 26-neighbours."""

    def __init__(self, voxels: np.ndarray) -> None:
        self.cells = np.argwhere(voxels)
        self.index = -np.ones(voxels.shape, dtype=np.int64)
        self.index[tuple(self.cells.T)] = np.arange(len(self.cells))
        shape = np.array(voxels.shape)
        self.neighbours: list[list[int]] = [[] for _ in range(len(self.cells))]
        for offset in NEIGHBOURS_26:
            target = self.cells + offset
            ok = np.all((target >= 0) & (target < shape), axis=1)
            ok[ok] = voxels[tuple(target[ok].T)]
            for a, b in zip(np.flatnonzero(ok), self.index[tuple(target[ok].T)]):
                self.neighbours[a].append(int(b))
        self.degree = np.array([len(n) for n in self.neighbours])

    def step(self, a: int, b: int) -> float:
        return float(np.linalg.norm(self.cells[a] - self.cells[b]))


def _key_nodes(v: _Voxels, shape: tuple[int, ...]) -> tuple[np.ndarray, list[int]]:
    """Node id per voxel (-1 for chain voxels) and the voxel standing for each node.

    Every junction voxel is a node of its own, numbered blob by blob: in a 3D skeleton a blob
    of touching junction voxels can run through a door into the next room, and one node for
    the whole blob would have straight edges through the wall, which no robot can follow.
    """
    node_of = -np.full(len(v.cells), 1, dtype=np.int64)
    anchors: list[int] = []
    junction = np.zeros(shape, dtype=bool)
    junction[tuple(v.cells[v.degree >= 3].T)] = True
    blobs, _ = ndimage.label(junction, structure=_CUBE)
    members = np.flatnonzero(v.degree >= 3)
    for voxel in members[np.argsort(blobs[tuple(v.cells[members].T)], kind='stable')]:
        anchors.append(int(voxel))
        node_of[voxel] = len(anchors) - 1
    for end in np.flatnonzero(v.degree <= 1):
        anchors.append(int(end))
        node_of[end] = len(anchors) - 1
    return node_of, anchors


def _walk(v: _Voxels, node_of: np.ndarray, start: int, first: int, used: set[tuple[int, int]]) -> list[int]:
    """Voxels from ``start`` through ``first`` along two-neighbour voxels to the next node voxel."""
    chain, previous, current = [start], start, first
    used.add((start, first))
    while True:
        chain.append(current)
        if node_of[current] >= 0:
            used.add((current, previous))
            return chain
        following = [n for n in v.neighbours[current] if n != previous and (current, n) not in used]
        if not following:
            return chain  # closed back on a visited stretch: ends here
        used.add((current, following[0]))
        used.add((following[0], current))
        previous, current = current, following[0]


_LEVEL = NEIGHBOURS_26[(NEIGHBOURS_26[:, 2] == 0)]
_DIRECTIONS = _LEVEL / np.linalg.norm(_LEVEL, axis=1, keepdims=True)  # the 8 level ones: the robot's footprint


def _samples(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Points every tenth of a voxel from ``a`` to ``b`` (voxel positions) and their fractions along it."""
    count = max(2, int(np.ceil(np.abs(b - a).max() * 10)) + 1)
    along = np.linspace(0.0, 1.0, count)[:, None]
    return a + along * (b - a), along


def line_is_free(free: np.ndarray, a: np.ndarray, b: np.ndarray, *, clearance: float = 0.0,
                 floors: Floors | None = None) -> bool:
    """Whether the straight segment between two voxel positions stays in free voxels.

    With ``clearance`` (voxels), every point of it also keeps that far from any voxel that
    is not free, probed in the 8 level directions, except within ``clearance`` of its ends (the
    robot stands at one; candidates and skeleton nodes keep their own clearance). A thin
    free line past a door jamb is not a way a robot's body fits through. With ``floors`` (a
    ground robot's), the floor under it also never rises or falls by more than a step, and its
    base's sides keep the base's radius a step's height over the floor.
    """
    points, along = _samples(a, b)
    cells = np.round(points).astype(np.int64)
    if not free[tuple(cells.T)].all():
        return False
    length = float(np.linalg.norm(b - a))
    if floors is not None:
        base = points[((along[:, 0] * length) > floors.radius) & ((1 - along[:, 0]) * length > floors.radius)]
        if not (floors.keeps_footing(cells) and floors.sides_clear(base, b - a)):
            return False
    if clearance <= 0:
        return True
    inner = points[((along[:, 0] * length) > clearance) & ((1 - along[:, 0]) * length > clearance)]
    probes = np.floor(inner[:, None, :] + clearance * _DIRECTIONS[None] + 0.5).astype(np.int64).reshape(-1, 3)
    inside = np.all((probes >= 0) & (probes < np.array(free.shape)), axis=1)
    return bool(inside.all() and free[tuple(probes.T)].all())


def contract(voxels: np.ndarray, *, origin: np.ndarray, resolution: float, spacing: float = 1.0,
             free: np.ndarray | None = None, floors: Floors | None = None) -> Graph:
    """The compact graph of a one-voxel skeleton (bool grid with ``origin`` and ``resolution``).

    With ``free`` (the free-space grid), a node is also placed wherever the straight edge
    from the previous node would leave free space, so every edge is a free straight line.
    With ``floors``, so is one wherever it would leave a ground robot's footing, and such an
    edge is dropped as one through a wall is.
    """
    v = _Voxels(voxels)
    if not len(v.cells):
        return empty_graph()
    node_of, anchors = _key_nodes(v, voxels.shape)
    edges: dict[tuple[int, int], float] = {}
    used: set[tuple[int, int]] = set()

    def node_at(cell: int) -> int:
        if node_of[cell] < 0:
            anchors.append(cell)
            node_of[cell] = len(anchors) - 1
        return int(node_of[cell])

    def link(a: int, b: int, length: float) -> None:
        if a != b:
            key = (min(a, b), max(a, b))
            edges[key] = min(edges.get(key, np.inf), length)

    def add_chain(chain: list[int]) -> None:
        last = int(node_of[chain[0]])
        run = v.step(anchors[last], chain[0]) * resolution  # from the junction's anchor to the member it leaves by
        for a, b in zip(chain[:-1], chain[1:]):
            if free is not None and node_of[a] < 0 and not line_is_free(free, v.cells[anchors[last]], v.cells[b],
                                                                          floors=floors):
                target = node_at(a)  # the straight edge would leave free space: a node where it still does not
                link(last, target, run)
                run, last = 0.0, target
            run += v.step(a, b) * resolution
            if node_of[b] >= 0 or run >= spacing or b == chain[-1]:
                target = node_at(b)
                run += v.step(b, anchors[target]) * resolution
                link(last, target, run)
                run, last = 0.0, target

    for start in np.flatnonzero(node_of >= 0).tolist():  # every junction member and end, not only anchors
        for first in v.neighbours[start]:
            if (start, first) not in used and node_of[first] != node_of[start]:
                add_chain(_walk(v, node_of, start, first, used))
    for cell in range(len(v.cells)):  # loops without any junction or end
        if node_of[cell] < 0 and not any((cell, n) in used for n in v.neighbours[cell]):
            anchors.append(cell)
            node_of[cell] = len(anchors) - 1
            for first in v.neighbours[cell]:
                if (cell, first) not in used:
                    add_chain(_walk(v, node_of, cell, first, used))
    cells = v.cells[anchors]
    if free is not None:
        _drop_edges_through_walls(edges, cells, free, floors)
    pairs = np.array(sorted(edges), dtype=np.int64).reshape(-1, 2)
    return Graph(cells, origin + (cells + 0.5) * resolution, pairs, np.array([edges[tuple(p)] for p in pairs]))


def _drop_edges_through_walls(edges: dict[tuple[int, int], float], cells: np.ndarray, free: np.ndarray,
                              floors: Floors | None = None) -> None:
    """Remove the edges whose straight line leaves free space (or the footing), longest first, where the graph
    stays connected."""
    bad = sorted((key for key in edges if not line_is_free(free, cells[key[0]].astype(float),
                                                             cells[key[1]].astype(float), floors=floors)),
                 key=lambda key: -edges[key])
    connected = nx.Graph(list(edges))
    for i, j in bad:
        connected.remove_edge(i, j)
        if nx.has_path(connected, i, j):
            del edges[(i, j)]
        else:  # the only way between its ends: kept, and the bridge checks each step
            connected.add_edge(i, j)
