"""The skeleton graph on synthetic free space: corridors, junctions, rooms joined by a door,
two floors by a stairwell."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from asr_skeleton.graph import contract, line_is_free
from asr_skeleton.skeleton import skeletonize

RESOLUTION = 0.3
CUBE = np.ones((3, 3, 3), dtype=bool)


def corridor(width: int, *, length: int = 20, height: int = 6) -> np.ndarray:
    free = np.zeros((length + 2, width + 2, height + 2), dtype=bool)
    free[1:-1, 1:-1, 1:-1] = True
    return free


def junction(kind: str, width: int = 3, arm: int = 8, height: int = 5) -> np.ndarray:
    size = 2 * arm + width
    free = np.zeros((size + 2, size + 2, height + 2), dtype=bool)
    low, high = arm + 1, arm + 1 + width
    z = slice(1, height + 1)
    free[low:high, 1:high, z] = True  # an arm from -y into the centre
    if kind in ('L', 'T', 'plus'):
        free[low:size + 1, low:high, z] = True  # to +x
    if kind in ('T', 'plus'):
        free[1:high, low:high, z] = True  # to -x
    if kind == 'plus':
        free[low:high, low:size + 1, z] = True  # to +y
    return free


def two_rooms() -> np.ndarray:
    free = np.zeros((30, 14, 10), dtype=bool)
    free[1:14, 1:13, 1:9] = True
    free[16:29, 1:13, 1:9] = True
    free[14:16, 5:8, 1:8] = True  # a door through a two-voxel wall
    return free


def two_floors() -> np.ndarray:
    free = np.zeros((26, 16, 20), dtype=bool)
    free[1:25, 1:15, 1:9] = True  # ground floor
    free[1:25, 1:15, 11:19] = True  # upper floor above a two-voxel slab
    free[18:23, 3:7, 9:11] = True  # the stairwell through the slab
    return free


def check_graph(free: np.ndarray) -> None:
    """One graph component per free component, nodes only in free space, edges through free space."""
    skeleton = skeletonize(free)
    graph = contract(skeleton.voxels, origin=np.zeros(3), resolution=RESOLUTION, spacing=1.0, free=free)
    components, count = ndimage.label(free, structure=CUBE)
    assert np.all(free[tuple(graph.cells.T)])
    assert all(skeleton.voxels[components == c].any() for c in range(1, count + 1))
    labels = graph_components(len(graph.cells), graph.edges)
    owner = components[tuple(graph.cells.T)]
    assert len(set(labels)) == count  # one graph component per free-space component ...
    for label in set(labels):
        assert len({owner[i] for i in range(len(labels)) if labels[i] == label}) == 1  # ... never spanning two
    for (a, b), length in zip(graph.edges, graph.lengths):
        assert length >= np.linalg.norm(graph.positions[a] - graph.positions[b]) - 1e-9
        assert segment_is_free(free, graph.cells[a], graph.cells[b])  # no edge passes through a non-free voxel
    return graph


def graph_components(count: int, edges: np.ndarray) -> list[int]:
    parent = list(range(count))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i
    for a, b in edges:
        parent[find(a)] = find(b)
    return [find(i) for i in range(count)]


def segment_is_free(free: np.ndarray, a: np.ndarray, b: np.ndarray) -> bool:
    samples = a + np.linspace(0, 1, 200)[:, None] * (b - a)
    return bool(free[tuple(np.round(samples).astype(int).T)].all())


@pytest.mark.parametrize('width', [1, 2, 3, 4, 6])
def test_corridors_of_even_and_odd_width_keep_a_connected_line(width: int) -> None:
    graph = check_graph(corridor(width))
    assert np.ptp(graph.positions[:, 0]) > 0.6 * 20 * RESOLUTION  # the line runs along the corridor


@pytest.mark.parametrize(('kind', 'ends'), [('L', 2), ('T', 3), ('plus', 4)])
def test_junctions_have_a_node_of_that_many_branches(kind: str, ends: int) -> None:
    graph = check_graph(junction(kind))
    degree = np.bincount(graph.edges.ravel(), minlength=len(graph.cells))
    arm_ends = 0
    for cell in graph.cells[degree == 1]:
        arm_ends += int(min(cell[0], cell[1]) <= 4 or max(cell[0], cell[1]) >= 15)
    assert arm_ends >= ends
    if kind != 'L':
        assert degree.max() >= 3


def test_two_rooms_and_their_door() -> None:
    free = two_rooms()
    graph = check_graph(free)
    left, right = graph.cells[:, 0] < 14, graph.cells[:, 0] >= 16
    assert left.any() and right.any()
    crossing = [(a, b) for a, b in graph.edges if left[a] != left[b]]
    assert crossing  # the door carries an edge


def test_two_floors_joined_by_a_stairwell() -> None:
    free = two_floors()
    graph = check_graph(free)
    ground, upper = graph.cells[:, 2] < 9, graph.cells[:, 2] >= 11
    assert ground.any() and upper.any()
    assert any(ground[a] != ground[b] for a, b in graph.edges) or (~ground & ~upper).any()


def test_separate_components_stay_separate() -> None:
    free = np.zeros((20, 10, 8), dtype=bool)
    free[1:8, 1:9, 1:7] = True
    free[11:19, 1:9, 1:7] = True  # a wall between, no door
    check_graph(free)


def test_no_free_space_gives_an_empty_graph() -> None:
    skeleton = skeletonize(np.zeros((5, 5, 5), dtype=bool))
    graph = contract(skeleton.voxels, origin=np.zeros(3), resolution=RESOLUTION)
    assert len(graph.cells) == 0 and len(graph.edges) == 0


def test_a_line_with_clearance_keeps_the_robots_radius_from_what_is_not_free() -> None:
    free = np.ones((12, 7, 1), bool)
    free[6, :2, 0] = free[6, 5:, 0] = False  # a wall across x with a door three voxels wide (y 2-4)
    a, b = np.array([1.0, 3.0, 0.0]), np.array([11.0, 3.0, 0.0])
    assert line_is_free(free, a, b) and line_is_free(free, a, b, clearance=0.5 - 1e-6)  # through the door's middle
    assert not line_is_free(free, a, b, clearance=1.5)  # wider than the door
    jamb = np.array([11.0, 1.5, 0.0])  # passes the door 0.3 voxels from its edge
    assert line_is_free(free, np.array([1.0, 2.1, 0.0]), jamb)
    assert not line_is_free(free, np.array([1.0, 2.1, 0.0]), jamb, clearance=0.5 - 1e-6)
    assert line_is_free(free, np.array([5.0, 1.0, 0.0]), np.array([5.0, 6.0, 0.0]), clearance=0.5 - 1e-6)
    near_end = free.copy()
    near_end[0, 3, 0] = False  # beside where the line starts: within the clearance of its end, not checked
    assert line_is_free(near_end, np.array([1.0, 3.0, 0.0]), np.array([4.0, 3.0, 0.0]), clearance=0.9)


@pytest.mark.parametrize(('size', 'door'), [((10, 10, 6), 4), ((12, 9, 7), 5), ((6, 12, 6), 6)])
def test_a_junction_blob_through_a_wide_door_gives_no_edge_through_the_wall(size: tuple[int, int, int],
                                                                              door: int) -> None:
    nx, ny, nz = size
    free = np.zeros((2 * nx + 3, ny + 2, nz + 2), bool)
    free[1:nx + 1, 1:ny + 1, 1:nz + 1] = free[nx + 2:2 * nx + 2, 1:ny + 1, 1:nz + 1] = True
    low = (ny - door) // 2 + 1
    free[nx + 1, low:low + door, 1:nz] = True  # one room beside the other, a door in the wall between
    graph = check_graph(free)  # one connected graph, and every edge a straight line through free voxels
    assert (graph.cells[:, 0] < nx + 1).any() and (graph.cells[:, 0] > nx + 1).any()
