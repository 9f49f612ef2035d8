"""The line skeleton of free space (paper IV.A.1): distance transform, slice-wise maxima, axis-wise thinning.

1. D = Euclidean distance of every free voxel to the nearest voxel that is not free
   (occupied or unknown: paths stay in known free space).
2. For each axis and each slice across it, the free voxels where D is a local maximum
   over the slice's 8-neighbourhood; their union over slices and axes is the surface
   skeleton.
3. Each slice of it across x, then y, then z is thinned to one voxel by 2D
   topology-preserving thinning, each stage's output the next stage's input.
4. Guards: the 2D thinnings can cut a 3D line or leave a free-space component without
   any skeleton voxel (scikit-image's 3D thinning loses even-thickness objects). Every
   free component without a voxel gets its deepest voxel, and the pieces inside one
   component are joined by the free-space path that keeps farthest from obstacles.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra, minimum_spanning_tree
from skimage.morphology import skeletonize as skeletonize_2d
from skimage.morphology import thin

NEIGHBOURS_26 = np.array([(i, j, k) for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1)
                          if (i, j, k) != (0, 0, 0)])
_CUBE = np.ones((3, 3, 3), dtype=bool)


class Skeleton(NamedTuple):
    """Skeleton voxels of a free-space grid and the distance field they came from."""

    voxels: np.ndarray  # bool, the grid's shape
    distance: np.ndarray  # float, voxels to the nearest non-free voxel (0 outside free space)
    components: np.ndarray  # int, 26-connected free-space component per voxel (0 outside)


def surface_skeleton(free: np.ndarray, distance: np.ndarray) -> np.ndarray:
    """Union over axes and slices of the free voxels where D is maximal in their slice's 8-neighbourhood."""
    surface = np.zeros(free.shape, dtype=bool)
    for axis in range(3):
        footprint = np.ones((3, 3, 3), dtype=bool)
        index = [slice(None)] * 3
        index[axis] = slice(0, 3, 2)  # only the slice itself, not its neighbours across the axis
        footprint[tuple(index)] = False
        peak = ndimage.maximum_filter(distance, footprint=footprint, mode='constant', cval=0.0)
        surface |= free & (distance >= peak)
    return surface


def thin_along(voxels: np.ndarray, axis: int) -> np.ndarray:
    """2D topology-preserving thinning of every slice across ``axis``."""
    result = np.zeros_like(voxels)
    for k in range(voxels.shape[axis]):
        index = [slice(None)] * 3
        index[axis] = k
        plane = voxels[tuple(index)]
        if plane.any():
            result[tuple(index)] = thin(plane)
    return result


def _free_graph(free: np.ndarray, distance: np.ndarray):
    """Free voxels as a 26-connected graph whose edges cost more near obstacles."""
    cells = np.argwhere(free)
    index = -np.ones(free.shape, dtype=np.int64)
    index[tuple(cells.T)] = np.arange(len(cells))
    rows, cols, weights = [], [], []
    shape = np.array(free.shape)
    for offset in NEIGHBOURS_26[len(NEIGHBOURS_26) // 2:]:  # one of each pair of opposite offsets; symmetrised below
        target = cells + offset
        ok = np.all((target >= 0) & (target < shape), axis=1)
        ok[ok] = free[tuple(target[ok].T)]
        a, b = np.flatnonzero(ok), index[tuple(target[ok].T)]
        rows.append(a)
        cols.append(b)
        depth = np.minimum(distance[tuple(cells[a].T)], distance[tuple(cells[b].T)])
        weights.append(np.linalg.norm(offset) / np.maximum(depth, 1e-3))
    rows, cols, weights = np.concatenate(rows), np.concatenate(cols), np.concatenate(weights)
    graph = coo_matrix((np.concatenate([weights, weights]),
                        (np.concatenate([rows, cols]), np.concatenate([cols, rows]))),
                       shape=(len(cells), len(cells))).tocsr()
    return cells, index, graph


def _join_pieces(free: np.ndarray, distance: np.ndarray, voxels: np.ndarray) -> np.ndarray:
    """Add to ``voxels`` the central free-space paths that join its pieces within each free component.

    One multi-source Dijkstra from every skeleton voxel splits free space by nearest
    piece; where two regions meet, the cheapest crossing joins those pieces, and a
    minimum spanning tree over the pieces picks the crossings to add.
    """
    pieces, count = ndimage.label(voxels, structure=_CUBE)
    if count <= 1:
        return voxels
    cells, index, graph = _free_graph(free, distance)
    piece_of = pieces[tuple(cells.T)]
    sources = index[tuple(np.argwhere(voxels).T)]
    cost, predecessors, nearest = dijkstra(graph, indices=sources, min_only=True, return_predecessors=True)
    region = np.where(nearest >= 0, piece_of[np.maximum(nearest, 0)], 0)
    edges = graph.tocoo()
    u, v = edges.row, edges.col
    crossing = (region[u] != region[v]) & (region[u] > 0) & (region[v] > 0)
    u, v = u[crossing], v[crossing]
    total = cost[u] + edges.data[crossing] + cost[v]
    best: dict[tuple[int, int], tuple[float, int, int]] = {}
    for a, b, c, x, y in zip(region[u], region[v], total, u, v):
        key = (min(a, b), max(a, b))
        if key not in best or c < best[key][0]:
            best[key] = (c, x, y)
    if not best:
        return voxels
    keys = list(best)
    pieces_graph = coo_matrix(([best[k][0] + 1e-9 for k in keys], ([k[0] for k in keys], [k[1] for k in keys])),
                              shape=(count + 1, count + 1)).tocsr()
    tree = minimum_spanning_tree(pieces_graph).tocoo()
    voxels = voxels.copy()
    for a, b in zip(tree.row, tree.col):
        _, x, y = best[(min(a, b), max(a, b))]
        for node in (x, y):  # each side back to the piece it is nearest to
            while node >= 0:
                voxels[tuple(cells[node])] = True
                node = predecessors[node]
    return voxels


def skeletonize(free: np.ndarray) -> Skeleton:
    """The one-voxel line skeleton of a boolean free-space grid, one connected piece per free component."""
    free = np.asarray(free, dtype=bool)
    components, count = ndimage.label(free, structure=_CUBE)
    if count == 0:
        return Skeleton(np.zeros(free.shape, dtype=bool), np.zeros(free.shape), components)
    distance = ndimage.distance_transform_edt(np.pad(free, 1))[1:-1, 1:-1, 1:-1]  # outside the grid is not free
    voxels = surface_skeleton(free, distance)
    for axis in range(3):
        voxels = thin_along(voxels, axis)
    return guarded(free, distance, voxels & free, components, count)


def guarded(free: np.ndarray, distance: np.ndarray, voxels: np.ndarray, components: np.ndarray, count: int) -> Skeleton:
    """``voxels`` with a voxel in every free component that has none, and its pieces per component joined."""
    voxels = voxels.copy()
    covered = np.unique(components[voxels])
    for component in set(range(1, count + 1)) - set(covered.tolist()):
        inside = np.where(components == component, distance, -1.0)
        voxels[np.unravel_index(int(np.argmax(inside)), free.shape)] = True
    return Skeleton(_join_pieces(free, distance, voxels), distance, components)


def voronoi_layer(free: np.ndarray, layer: int) -> Skeleton:
    """The generalised Voronoi diagram (2D medial axis) of one horizontal layer of free space, guarded alike."""
    only = np.zeros(free.shape, dtype=bool)
    distance = np.zeros(free.shape)
    if not 0 <= layer < free.shape[2] or not free[:, :, layer].any():
        return Skeleton(only, distance, np.zeros(free.shape, dtype=np.int32))
    plane = free[:, :, layer]
    only[:, :, layer] = plane
    distance[:, :, layer] = ndimage.distance_transform_edt(np.pad(plane, 1))[1:-1, 1:-1]
    voxels = np.zeros(free.shape, dtype=bool)
    voxels[:, :, layer] = skeletonize_2d(plane)
    components, count = ndimage.label(only, structure=_CUBE)
    return guarded(only, distance, voxels, components, count)
