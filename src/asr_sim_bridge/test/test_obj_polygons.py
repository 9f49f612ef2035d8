"""Ear clipping of concave OBJ polygons: exact cover of the polygon, its winding kept, only concave faces rewritten."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from asr_sim_bridge.sim.obj_polygons import ear_clip, newell_normal, triangulate_concave_polygons

# A wall 4 m long and 2.4 m high with a 1 m door from the floor, as one face (y = 0, normal -y).
DOOR_WALL = np.array([(0, 0, 0), (1.5, 0, 0), (1.5, 0, 2.0), (2.5, 0, 2.0), (2.5, 0, 0), (4, 0, 0), (4, 0, 2.4),
                      (0, 0, 2.4)], float)


def areas(points: np.ndarray, triangles: list[tuple[int, int, int]]) -> np.ndarray:
    """Doubled signed areas of the triangles along the polygon's normal."""
    normal = newell_normal(points)
    corners = points[np.array(triangles)]
    crossed = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    return crossed @ normal / np.linalg.norm(normal)


def test_a_wall_with_a_door_is_cut_around_the_door_not_across_it() -> None:
    triangles = ear_clip(DOOR_WALL)

    assert len(triangles) == len(DOOR_WALL) - 2
    assert np.all(areas(DOOR_WALL, triangles) > 0)  # each keeps the face's winding
    assert np.isclose(areas(DOOR_WALL, triangles).sum() / 2, 4 * 2.4 - 1 * 2.0)
    centroids = DOOR_WALL[np.array(triangles)].mean(axis=1)
    in_door = (centroids[:, 0] > 1.5) & (centroids[:, 0] < 2.5) & (centroids[:, 2] < 2.0)
    assert not in_door.any()


def test_the_fan_trimesh_would_make_covers_the_door() -> None:
    """Why the ear clipping is needed: the fan from the first corner crosses the door."""
    fan = [(0, k, k + 1) for k in range(1, len(DOOR_WALL) - 1)]
    assert not np.isclose(np.abs(areas(DOOR_WALL, fan)).sum() / 2, 4 * 2.4 - 1 * 2.0)


def test_an_l_shaped_floor_with_corners_along_its_edges_is_covered_exactly() -> None:
    """CAD exports put extra corners on straight edges (T-junctions); they are kept and never cut across."""
    floor = np.array([(0, 0, 0), (1, 0, 0), (2, 0, 0), (2, 1, 0), (1, 1, 0), (1, 2, 0), (0, 2, 0), (0, 1, 0)], float)
    triangles = ear_clip(floor)
    assert len(triangles) == len(floor) - 2
    assert np.all(areas(floor, triangles) > 0)
    assert np.isclose(areas(floor, triangles).sum() / 2, 3.0)
    centroids = floor[np.array(triangles)].mean(axis=1)
    assert not ((centroids[:, 0] > 1) & (centroids[:, 1] > 1)).any()  # the notch stays open


@st.composite
def star_polygons(draw) -> np.ndarray:
    """Simple polygons in a tilted plane: corners at increasing angles around a centre, radii at random."""
    count = draw(st.integers(4, 12))
    angles = np.sort(np.array(draw(st.lists(st.floats(0, 2 * np.pi, exclude_max=True), min_size=count,
                                            max_size=count, unique=True))))
    radii = np.array(draw(st.lists(st.floats(0.2, 3.0), min_size=count, max_size=count)))
    gaps = np.diff(np.append(angles, angles[0] + 2 * np.pi))
    if gaps.max() >= np.pi - 1e-3 or gaps.min() < 1e-3:  # the centre must see every edge from inside
        angles = np.linspace(0, 2 * np.pi, count, endpoint=False)
    flat = np.stack([radii * np.cos(angles), radii * np.sin(angles), np.zeros(count)], axis=1)
    tilt = np.array([[1, 0, 0], [0, np.cos(0.7), -np.sin(0.7)], [0, np.sin(0.7), np.cos(0.7)]])
    points = flat @ tilt.T + np.array([5.0, -2.0, 1.0])
    return points[::-1] if draw(st.booleans()) else points


@settings(max_examples=200, deadline=None, derandomize=True)
@given(star_polygons())
def test_ear_clipping_covers_any_simple_polygon_exactly_with_its_winding(points: np.ndarray) -> None:
    triangles = ear_clip(points)
    polygon_area = np.linalg.norm(newell_normal(points)) / 2
    assert len(triangles) == len(points) - 2
    assert sorted({corner for triangle in triangles for corner in triangle}) == list(range(len(points)))
    assert np.all(areas(points, triangles) > -1e-9)
    assert np.isclose(areas(points, triangles).sum() / 2, polygon_area)


def test_only_concave_faces_are_rewritten_with_their_references_and_relative_indices() -> None:
    vertices = ''.join(f'v {x} {y} {z}\n' for x, y, z in DOOR_WALL)
    text = (f'mtllib wall.mtl\n{vertices}vt 0 0\nusemtl plaster\n'
            'f 1 6 7 8\n'  # convex: left to trimesh's fan
            'f -8/1 -7/1 -6/1 -5/1 -4/1 -3/1 -2/1 -1/1\n'  # the door wall, uv references, relative indices
            'f 1 2 3\n').encode()

    rewritten = triangulate_concave_polygons(text)

    assert rewritten.concave == 1
    lines = rewritten.text.decode().splitlines()
    assert lines[:12] == text.decode().splitlines()[:12]  # up to the convex quad, as it was
    faces = [line.split()[1:] for line in lines[12:-1]]
    assert len(faces) == 6 and all(len(face) == 3 and all(token.endswith('/1') for token in face) for face in faces)
    corners = [[int(token.split('/')[0]) + 8 for token in face] for face in faces]
    assert sorted(tuple(face) for face in corners) == sorted(tuple(face) for face in ear_clip(DOOR_WALL))
    assert lines[-1] == 'f 1 2 3'


def test_an_obj_without_concave_polygons_is_left_alone() -> None:
    convex = b'v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n'
    assert triangulate_concave_polygons(convex) == (None, 0)
    assert triangulate_concave_polygons(b'v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\n') == (None, 0)
    assert triangulate_concave_polygons(b'v 0 0 0\nf 1 2 x 4\n') == (None, 0)  # malformed: trimesh says why
