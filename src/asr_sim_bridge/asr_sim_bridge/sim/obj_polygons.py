"""Concave OBJ polygons, cut into triangles by ear clipping before trimesh fans them.

trimesh triangulates an n-gon as a fan from its first corner, which is right for a
convex polygon and can be wrong for a concave one (an L-shaped floor, a wall around a
door as one face): fan triangles then cover area outside the polygon, a phantom surface
that can close a door. Here each concave polygon's face line is replaced by the face
lines of its ear-clipped triangles, with the same vertex, uv and normal references, so
the rest of the OBJ (materials, uvs, groups) reads as before. Convex polygons are left
to trimesh.
"""

from __future__ import annotations

import re
import warnings
from typing import NamedTuple

import numpy as np

_VERTEX = re.compile(rb'^v[ \t]+(\S+[ \t]+\S+[ \t]+\S+)', re.MULTILINE)  # x y z, colours after
POLYGON_FACE = re.compile(rb'^f((?:[ \t]+\S+){4,})[ \t]*\r?$', re.MULTILINE)  # a face of 4+ corners
_REFERENCE_TAIL = re.compile(rb'/\S*')  # a corner's uv and normal references
_TURN = 1e-9  # a corner turning against the polygon's normal by more than this (sine) is reflex


class Retriangulated(NamedTuple):
    """The OBJ text with its concave polygons as triangles (None when it had none), and how many there were."""

    text: bytes | None
    concave: int


def triangulate_concave_polygons(data: bytes) -> Retriangulated:
    """Replace each concave polygon face of OBJ text ``data`` by its ear-clipped triangles."""
    faces = POLYGON_FACE.findall(data)
    if not faces:
        return Retriangulated(None, 0)
    numbers = _numbers(b'\n'.join(_VERTEX.findall(data)), float)
    references = b'\n'.join(faces)
    references = _REFERENCE_TAIL.sub(b'', references) if b'/' in references else references
    sizes = _tokens_per_line(references)
    indices = _numbers(references, np.int64)
    if numbers is None or indices is None or len(numbers) % 3 or len(indices) != sizes.sum():
        return Retriangulated(None, 0)  # a malformed vertex or reference: left to trimesh, which says what is wrong
    positions = numbers.reshape(-1, 3)
    defined = _vertices_before_each_polygon(data) if (indices < 0).any() else None
    concave = _concave_polygons(indices, sizes, positions, defined)
    if not concave:
        return Retriangulated(None, 0)
    pieces, end = [], 0
    for row, face in enumerate(POLYGON_FACE.finditer(data)):
        if row in concave:
            tokens = face.group(1).split()
            triangles = ear_clip(positions[concave[row]])
            pieces += [data[end:face.start()],
                       b'\n'.join(b'f ' + b' '.join(tokens[k] for k in triangle) for triangle in triangles)]
            end = face.end()
    pieces.append(data[end:])
    return Retriangulated(b''.join(pieces), len(concave))


def _numbers(text: bytes, dtype: type) -> np.ndarray | None:
    """The whitespace-separated numbers of ``text`` (numpy's C parser); None if one is malformed."""
    with warnings.catch_warnings():
        warnings.simplefilter('error', DeprecationWarning)  # numpy's word for a word it could not read
        try:
            return np.fromstring(text.decode('ascii', 'replace'), dtype=dtype, sep=' ') if text else np.zeros(0, dtype)
        except (ValueError, DeprecationWarning):
            return None


def _tokens_per_line(text: bytes) -> np.ndarray:
    """How many whitespace-separated words each line of ``text`` holds (counted on its bytes at once)."""
    characters = np.frombuffer(text, np.uint8)
    newline = characters == ord('\n')
    blank = newline | (characters == ord(' ')) | (characters == ord('\t')) | (characters == ord('\r'))
    starts = ~blank & np.concatenate([[True], blank[:-1]])
    line_ends = np.append(np.nonzero(newline)[0], len(characters))
    return np.diff(np.concatenate([[0], np.cumsum(starts)[line_ends - 1]]))


def _vertices_before_each_polygon(data: bytes) -> np.ndarray:
    """How many vertices the OBJ defines before each polygon face: relative references count back from it."""
    vertices = np.array([line.start() for line in _VERTEX.finditer(data)], dtype=np.int64)
    return np.searchsorted(vertices, [face.start() for face in POLYGON_FACE.finditer(data)])


def _concave_polygons(indices: np.ndarray, sizes: np.ndarray, positions: np.ndarray,
                      defined: np.ndarray | None) -> dict[int, np.ndarray]:
    """The concave polygons' corner vertices (0-based) by face row; unusable references are left to trimesh."""
    offsets = np.concatenate([[0], np.cumsum(sizes)])
    concave = {}
    for size in np.unique(sizes):
        rows = np.nonzero(sizes == size)[0]
        corners = indices[offsets[rows][:, None] + np.arange(size)]
        before = defined[rows, None] if defined is not None else 0
        corners = np.where(corners < 0, before + corners, corners - 1)
        usable = np.nonzero(((corners >= 0) & (corners < len(positions))).all(axis=1))[0]
        for k in usable[_is_concave(positions[corners[usable]])]:
            concave[int(rows[k])] = corners[k]
    return concave


def newell_normal(points: np.ndarray) -> np.ndarray:
    """The polygons' (..., N, 3) normals by Newell's method: twice the area, along the winding's normal."""
    return np.cross(points, np.roll(points, -1, axis=-2)).sum(axis=-2)


def _is_concave(points: np.ndarray) -> np.ndarray:
    """Per polygon of (M, N, 3): whether a corner turns against the polygon's normal (a reflex corner)."""
    normal = newell_normal(points)
    turns = np.cross(points - np.roll(points, 1, axis=1), np.roll(points, -1, axis=1) - points)
    along = np.einsum('mnk,mk->mn', turns, normal)
    scale = np.linalg.norm(turns, axis=2) * np.linalg.norm(normal, axis=1)[:, None]
    return (along < -_TURN * scale).any(axis=1)


def ear_clip(points: np.ndarray) -> list[tuple[int, int, int]]:
    """Triangles (corner indices, the polygon's winding) of a simple polygon (N, 3), by ear clipping.

    The polygon is projected along its normal's largest axis. A self-intersecting polygon
    can run out of ears: the rest is then fanned, as trimesh would.
    """
    normal = newell_normal(points)
    flat = np.delete(points, int(np.argmax(np.abs(normal))), axis=1)
    order = list(range(len(points)))
    reversed_winding = _doubled_area(flat) < 0
    if reversed_winding:
        order.reverse()  # counter-clockwise in the projection
    triangles = []
    while len(order) > 3:
        ear = next((k for k in range(len(order)) if _is_ear(flat, order, k)), None)
        if ear is None:
            break
        triangles.append((order[ear - 1], order[ear], order[(ear + 1) % len(order)]))
        del order[ear]
    triangles += [(order[0], order[k], order[k + 1]) for k in range(1, len(order) - 1)]
    return [(a, c, b) for a, b, c in triangles] if reversed_winding else triangles


def _doubled_area(flat: np.ndarray) -> float:
    x, y = flat[:, 0], flat[:, 1]
    return float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def _is_ear(flat: np.ndarray, order: list[int], k: int) -> bool:
    """Whether corner ``order[k]`` is convex and its triangle holds no other corner (boundary included)."""
    a, b, c = flat[order[k - 1]], flat[order[k]], flat[order[(k + 1) % len(order)]]
    if _cross(a, b, c) <= 0:
        return False
    corners = {order[k - 1], order[k], order[(k + 1) % len(order)]}
    others = flat[[v for v in order if v not in corners]]
    if not len(others):
        return True
    inside = (_cross(a, b, others) >= 0) & (_cross(b, c, others) >= 0) & (_cross(c, a, others) >= 0)
    return not inside.any()


def _cross(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """The z of (b - a) x (c - b) in the plane, for one or many ``c``."""
    return (b[0] - a[0]) * (c[..., 1] - b[1]) - (b[1] - a[1]) * (c[..., 0] - b[0])
