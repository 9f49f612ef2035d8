"""Mesh-file scenes: PLY vertex colours, OBJ/GLB textures, up axis, estimated free space, errors."""

from __future__ import annotations

import json
import struct
from pathlib import Path

import numpy as np
import open3d as o3d
import pytest

from asr_common.errors import SceneError
from asr_common.geometry import camera_pose
from asr_sim_bridge.sim.mesh_files import (
    ConstantColour,
    TexturedMaterials,
    VertexColours,
    load_mesh_scene,
    up_rotation,
)
from asr_sim_bridge.sim.scene import Scene

RED, GREEN, BLUE, YELLOW = (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0), (1.0, 1.0, 0.0)
# Box corners: bit 0 picks x, bit 1 y, bit 2 z (0 low, 1 high).
BOX_FACES = {
    'floor': [[0, 2, 3], [0, 3, 1]], 'ceiling': [[4, 5, 7], [4, 7, 6]],
    'walls': [[0, 1, 5], [0, 5, 4], [2, 6, 7], [2, 7, 3], [0, 4, 6], [0, 6, 2], [1, 3, 7], [1, 7, 5]],
}
FLOOR_SPOTS = {(1.0, 3.0): RED, (3.0, 3.0): GREEN, (1.0, 1.0): BLUE, (3.0, 1.0): YELLOW}  # room [0, 4]^2


def box_corners(low: tuple[float, ...], high: tuple[float, ...]) -> np.ndarray:
    low_high = np.array([low, high], dtype=float)
    return np.array([[low_high[(i >> axis) & 1, axis] for axis in range(3)] for i in range(8)])


def box_mesh(low: tuple[float, ...], high: tuple[float, ...]) -> o3d.geometry.TriangleMesh:
    """A closed box surface (12 triangles)."""
    triangles = np.concatenate([BOX_FACES['floor'], BOX_FACES['ceiling'], BOX_FACES['walls']])
    return o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(box_corners(low, high)),
                                     o3d.utility.Vector3iVector(triangles))


def quad_mesh(corners: list[list[float]]) -> o3d.geometry.TriangleMesh:
    return o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(np.array(corners, dtype=float)),
                                     o3d.utility.Vector3iVector(np.array([[0, 1, 2], [0, 2, 3]])))


def write_mesh(path: Path, mesh: o3d.geometry.TriangleMesh) -> Path:
    assert o3d.io.write_triangle_mesh(str(path), mesh)
    return path


def quadrant_texture(path: Path) -> Path:
    """An 8x8 PNG: top-left red, top-right green, bottom-left blue, bottom-right yellow (row 0 on top)."""
    image = np.zeros((8, 8, 3), dtype=np.uint8)
    image[:4, :4], image[:4, 4:], image[4:, :4], image[4:, 4:] = [np.array(c) * 255 for c in (RED, GREEN, BLUE, YELLOW)]
    assert o3d.io.write_image(str(path), o3d.geometry.Image(image))
    return path


def cast(scene: Scene, origins: np.ndarray, directions: np.ndarray) -> tuple[np.ndarray, ...]:
    """Triangle ids, barycentric uvs, points and normals of rays that must all hit."""
    origins, directions = np.broadcast_arrays(np.atleast_2d(origins), np.atleast_2d(directions))
    result = scene.raycasting_scene().cast_rays(o3d.core.Tensor(np.hstack([origins, directions]).astype(np.float32)))
    t_hit = result['t_hit'].numpy()
    assert np.isfinite(t_hit).all()
    points = origins + t_hit[:, None] * directions
    return result['primitive_ids'].numpy(), result['primitive_uvs'].numpy(), points, result['primitive_normals'].numpy()


def floor_colours(scene: Scene, spots: list[tuple[float, float]], *, height: float = 1.0) -> np.ndarray:
    origins = np.array([[x, y, height] for x, y in spots])
    return scene.colour(*cast(scene, origins, np.array([0.0, 0.0, -1.0])))


# --- PLY vertex colours ------------------------------------------------------------


def test_ply_vertex_colours_interpolate_barycentrically_at_ray_hits(tmp_path: Path) -> None:
    low, high = np.array([0.0, 0.0, 0.0]), np.array([4.0, 3.0, 2.5])
    mesh = box_mesh(tuple(low), tuple(high))
    mesh.vertex_colors = o3d.utility.Vector3dVector((np.asarray(mesh.vertices) - low) / (high - low))
    scene = load_mesh_scene(write_mesh(tmp_path / 'room.ply', mesh), free_space_resolution=0.25)
    assert isinstance(scene.colour, VertexColours)
    # Colour is linear in position, so exact interpolation gives back the normalised hit point.
    directions = np.random.default_rng(3).normal(size=(200, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    triangles, uvs, points, normals = cast(scene, np.array([1.3, 1.1, 0.9]), directions)
    colours = scene.colour(triangles, uvs, points, normals)
    assert colours.shape == (200, 3)
    np.testing.assert_allclose(colours, (points - low) / (high - low), atol=1e-3)


def test_mesh_without_colours_or_textures_is_grey(tmp_path: Path) -> None:
    scene = load_mesh_scene(write_mesh(tmp_path / 'plain.ply', box_mesh((0, 0, 0), (2, 2, 2))),
                            free_space_resolution=0.25)
    assert isinstance(scene.colour, ConstantColour)
    np.testing.assert_allclose(floor_colours(scene, [(0.5, 0.5), (1.5, 1.2)]), 0.5)


# --- OBJ and GLB textures ---------------------------------------------------------------


def write_textured_obj(folder: Path, *, plain_first: bool = False, uv_per_corner: bool = False) -> Path:
    """A 4 x 4 x 2 m room: floor textured with uv = (x, y) / 4 (OBJ: v up), walls and ceiling untextured.

    ``uv_per_corner``: a uv line per face corner, as exporters write seams, so that a
    vertex has several uv indices and the uv indices are not the vertex indices.
    """
    quadrant_texture(folder / 'quadrants.png')
    materials = ['newmtl floor\nKd 1 1 1\nmap_Kd quadrants.png\n', 'newmtl plain\nKd 0.2 0.8 0.2\n']
    (folder / 'room.mtl').write_text('\n'.join(materials[::-1] if plain_first else materials))
    corners = box_corners((0, 0, 0), (4, 4, 2))
    lines = ['mtllib room.mtl'] + [f'v {x} {y} {z}' for x, y, z in corners]
    floor_corners = [a for face in BOX_FACES['floor'] for a in face]
    uv_corners = floor_corners if uv_per_corner else range(len(corners))
    lines += [f'vt {corners[a][0] / 4} {corners[a][1] / 4}' for a in uv_corners]
    uv_index = iter(range(1, len(floor_corners) + 1))
    floor = ['usemtl floor'] + ['f ' + ' '.join(f'{a + 1}/{next(uv_index) if uv_per_corner else a + 1}' for a in face)
                                for face in BOX_FACES['floor']]
    plain = ['usemtl plain'] + [f'f {a + 1} {b + 1} {c + 1}' for a, b, c in BOX_FACES['ceiling'] + BOX_FACES['walls']]
    lines += plain + floor if plain_first else floor + plain
    path = folder / 'room.obj'
    path.write_text('\n'.join(lines) + '\n')
    return path


@pytest.mark.parametrize(('plain_first', 'uv_per_corner'), [(False, False), (True, False), (False, True)])
def test_obj_texture_lookup_returns_the_texel_under_the_hit(tmp_path: Path, plain_first: bool,
                                                            uv_per_corner: bool) -> None:
    # Open3D keeps uvs only for the textured part: they must still land on the right triangles.
    scene = load_mesh_scene(write_textured_obj(tmp_path, plain_first=plain_first, uv_per_corner=uv_per_corner),
                            free_space_resolution=0.25)
    assert len(scene.mesh.triangle_uvs) == 3 * len(scene.mesh.triangles)
    assert isinstance(scene.colour, TexturedMaterials)
    np.testing.assert_allclose(floor_colours(scene, list(FLOOR_SPOTS)), list(FLOOR_SPOTS.values()), atol=1e-6)
    # The untextured material is drawn in its Kd colour.
    ceiling = scene.colour(*cast(scene, np.array([[1.0, 3.0, 1.0], [2.5, 0.5, 1.0]]), np.array([0.0, 0.0, 1.0])))
    np.testing.assert_allclose(ceiling, [[0.2, 0.8, 0.2]] * 2, atol=1 / 255)


def test_obj_materials_without_textures_keep_their_kd_colour_up_to_the_shared_corners(tmp_path: Path) -> None:
    """A floor and walls of two Kd colours sharing their corner vertices: no colour runs into the other."""
    (tmp_path / 'plain.mtl').write_text('newmtl floor\nKd 0.9 0.1 0.1\nnewmtl walls\nKd 0.1 0.1 0.9\n'
                                        'newmtl unreadable\nKd x 0 0\n')
    corners = box_corners((0, 0, 0), (4, 4, 2))
    lines = ['mtllib plain.mtl'] + [f'v {x} {y} {z}' for x, y, z in corners]
    lines += ['usemtl floor'] + [f'f {a + 1} {b + 1} {c + 1}' for a, b, c in BOX_FACES['floor']]
    lines += ['usemtl walls'] + [f'f {a + 1} {b + 1} {c + 1}' for a, b, c in BOX_FACES['walls']]
    lines += ['usemtl unreadable'] + [f'f {a + 1} {b + 1} {c + 1}' for a, b, c in BOX_FACES['ceiling']]
    (tmp_path / 'plain.obj').write_text('\n'.join(lines) + '\n')
    scene = load_mesh_scene(tmp_path / 'plain.obj', free_space_resolution=0.25)
    near_the_corner = np.array([[0.05, 0.05, 1.0], [0.05, 2.0, 0.05], [2.0, 2.0, 1.0]])
    hits = cast(scene, near_the_corner, np.array([[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]))
    np.testing.assert_allclose(scene.colour(*hits), [[0.9, 0.1, 0.1], [0.1, 0.1, 0.9], [0.5, 0.5, 0.5]],
                               atol=1 / 255)  # floor, wall, and the grey fallback for the unreadable Kd


def test_texture_lookup_repeats_and_blends_bilinearly(tmp_path: Path) -> None:
    scene = load_mesh_scene(write_textured_obj(tmp_path), free_space_resolution=0.25)
    triangles, uvs, points, normals = cast(scene, np.array([[1.0, 3.0, 1.0]]), np.array([0.0, 0.0, -1.0]))
    corner_uvs = scene.colour.corner_uvs.copy()
    shifted = scene.colour._replace(corner_uvs=corner_uvs + np.float32(2.0))  # whole turns of the texture
    np.testing.assert_allclose(shifted(triangles, uvs, points, normals), [RED], atol=1e-5)
    # Halfway between the red and green quadrants (u = 0.5 on an 8 texel row) mixes them evenly.
    middle = floor_colours(scene, [(2.0, 3.0)])
    np.testing.assert_allclose(middle, [[0.5, 0.5, 0.0]], atol=1e-5)


def glb_bytes(primitives: list[tuple[np.ndarray, np.ndarray | None, np.ndarray, int]], png: bytes) -> bytes:
    """A minimal GLB (Open3D 0.19 cannot write one with uvs); primitives: positions, uvs, triangles, material."""
    blobs: list[bytes] = []
    accessors: list[dict] = []

    def accessor(array: np.ndarray, component: int, kind: str) -> int:
        blobs.append(array.tobytes())
        entry = {'bufferView': len(blobs) - 1, 'componentType': component, 'count': len(array), 'type': kind}
        if kind == 'VEC3':
            entry.update(min=array.min(axis=0).tolist(), max=array.max(axis=0).tolist())
        accessors.append(entry)
        return len(accessors) - 1

    meshes = []
    for positions, uvs, triangles, material in primitives:
        attributes = {'POSITION': accessor(positions.astype(np.float32), 5126, 'VEC3')}
        if uvs is not None:
            attributes['TEXCOORD_0'] = accessor(uvs.astype(np.float32), 5126, 'VEC2')
        indices = accessor(triangles.astype(np.uint32).ravel(), 5125, 'SCALAR')
        meshes.append({'primitives': [{'attributes': attributes, 'indices': indices, 'material': material}]})
    blobs.append(png)
    views, binary = [], b''
    for blob in blobs:
        views.append({'buffer': 0, 'byteOffset': len(binary), 'byteLength': len(blob)})
        binary += blob + b'\0' * (-len(blob) % 4)
    document = {
        'asset': {'version': '2.0'}, 'scene': 0, 'scenes': [{'nodes': list(range(len(meshes)))}],
        'nodes': [{'mesh': i} for i in range(len(meshes))], 'meshes': meshes, 'accessors': accessors,
        'bufferViews': views, 'buffers': [{'byteLength': len(binary)}],
        'images': [{'bufferView': len(blobs) - 1, 'mimeType': 'image/png'}], 'textures': [{'source': 0}],
        'materials': [{'pbrMetallicRoughness': {'baseColorTexture': {'index': 0}}},
                      {'pbrMetallicRoughness': {'baseColorFactor': [0.2, 0.8, 0.2, 1.0]}}],
    }
    text = json.dumps(document).encode()
    text += b' ' * (-len(text) % 4)
    header = struct.pack('<III', 0x46546C67, 2, 28 + len(text) + len(binary))
    json_chunk = struct.pack('<II', len(text), 0x4E4F534A) + text
    return header + json_chunk + struct.pack('<II', len(binary), 0x004E4942) + binary


def write_y_up_glb(folder: Path, *, plain_first: bool = False) -> Path:
    """The textured 4 x 4 x 2 m room of the OBJ test, stored y-up with glTF uvs (v down), as Habitat ships."""
    world = box_corners((0, 0, 0), (4, 4, 2))
    stored = world @ up_rotation('y')  # inverse of the y-up -> z-up turn
    uvs = np.column_stack([world[:, 0] / 4, 1.0 - world[:, 1] / 4])
    png = quadrant_texture(folder / 'quadrants.png').read_bytes()
    rest = np.array(BOX_FACES['ceiling'] + BOX_FACES['walls'])
    path = folder / 'habitat_room.glb'
    primitives = [(stored, uvs, np.array(BOX_FACES['floor']), 0), (stored, None, rest, 1)]
    path.write_bytes(glb_bytes(primitives[::-1] if plain_first else primitives, png))
    return path


@pytest.mark.parametrize('plain_first', [False, True])
def test_glb_y_up_turns_to_z_up_and_keeps_its_texture(tmp_path: Path, plain_first: bool) -> None:
    path = write_y_up_glb(tmp_path, plain_first=plain_first)
    low, high = load_mesh_scene(path, free_space_resolution=0.25).bounds  # read as stored: y up
    np.testing.assert_allclose([low, high], [[0, 0, -4], [4, 2, 0]], atol=1e-6)
    scene = load_mesh_scene(path, up_axis='y', free_space_resolution=0.25)
    np.testing.assert_allclose(scene.bounds, [[0, 0, 0], [4, 4, 2]], atol=1e-6)
    assert isinstance(scene.colour, TexturedMaterials)
    np.testing.assert_allclose(floor_colours(scene, list(FLOOR_SPOTS)), list(FLOOR_SPOTS.values()), atol=1e-6)
    assert_ground_start(scene, centre=(2.0, 2.0), floor=0.0)
    assert scene.name == 'habitat_room'


@pytest.mark.parametrize(('axis', 'z_range'), [
    ('z', (3, 6)), ('-z', (-6, -3)), ('y', (2, 4)), ('-y', (-4, -2)), ('x', (1, 2)), ('-x', (-2, -1)),
])
def test_up_axis_becomes_world_z(tmp_path: Path, axis: str, z_range: tuple[float, float]) -> None:
    rotation = up_rotation(axis)
    np.testing.assert_allclose(np.linalg.det(rotation), 1.0)
    unit = np.zeros(3)
    unit['xyz'.index(axis[-1])] = -1.0 if axis.startswith('-') else 1.0
    np.testing.assert_allclose(rotation @ unit, [0, 0, 1])
    path = write_mesh(tmp_path / 'box.ply', box_mesh((1, 2, 3), (2, 4, 6)))
    low, high = load_mesh_scene(path, up_axis=axis, free_space_resolution=0.25).bounds
    np.testing.assert_allclose([low[2], high[2]], z_range, atol=1e-9)


def test_y_up_turn_is_the_habitat_convention() -> None:
    np.testing.assert_allclose(up_rotation('y') @ [1.0, 2.0, 3.0], [1.0, -3.0, 2.0])


# --- free space ------------------------------------------------------------------


def test_free_space_fills_the_room_of_the_start_and_not_a_closed_box_beside_it(tmp_path: Path) -> None:
    mesh = box_mesh((0, 0, 0), (4, 4, 2.4)) + box_mesh((5, 0, 0), (7, 2, 2))
    scene = load_mesh_scene(write_mesh(tmp_path / 'two.ply', mesh), start_position=np.array([2.0, 2.0, 1.2]))
    free = scene.free_space
    assert not free.exact and free.resolution == pytest.approx(0.1)
    assert free.contains(np.array([[2.0, 2.0, 1.2], [0.2, 0.2, 0.2], [3.8, 3.8, 2.2], [0.2, 3.7, 1.0]])).all()
    outside = np.array([[6.0, 1.0, 1.0], [4.5, 1.0, 1.0], [6.0, 3.0, 1.0], [-1.0, 2.0, 1.0], [2.0, 2.0, 3.0]])
    assert not free.contains(outside).any()
    centres = free.centres()
    assert np.all((centres > 0.0) & (centres < [4.0, 4.0, 2.4]))
    assert 0.8 * 40 * 40 * 24 < len(centres) <= 40 * 40 * 24
    # Started inside the closed box, the free space is that box only.
    boxed = load_mesh_scene(tmp_path / 'two.ply', start_position=np.array([6.0, 1.0, 1.0])).free_space
    assert boxed.contains(np.array([[6.0, 1.0, 1.0], [5.2, 1.8, 1.8]])).all()
    assert not boxed.contains(np.array([[2.0, 2.0, 1.2], [4.5, 1.0, 1.0]])).any()


def divided_room(tmp_path: Path) -> Path:
    """A 4 x 2 x 2 m box split at x = 2 by a wall lying exactly on a 0.1 m voxel face."""
    wall = quad_mesh([[2, 0, 0], [2, 2, 0], [2, 2, 2], [2, 0, 2]])
    return write_mesh(tmp_path / 'divided.ply', box_mesh((0, 0, 0), (4, 2, 2)) + wall)


def test_free_space_does_not_leak_through_a_wall_on_a_voxel_face(tmp_path: Path) -> None:
    scene = load_mesh_scene(divided_room(tmp_path), start_position=np.array([1.0, 1.0, 1.0]))
    assert scene.free_space.contains(np.array([[1.0, 1.0, 1.0], [1.8, 1.0, 1.0]])).all()
    assert not scene.free_space.contains(np.array([[3.0, 1.0, 1.0], [2.2, 1.0, 1.0]])).any()


def assert_ground_start(scene: Scene, *, centre: tuple[float, float], floor: float, height: float = 1.2) -> None:
    """The start is a voxel centre about ``height`` above the floor, in the column nearest ``centre``."""
    start, resolution = scene.start_pose.position, scene.free_space.resolution
    assert np.all(np.abs(start[:2] - centre) <= resolution / 2 + 1e-9), start
    assert abs(start[2] - (floor + height)) <= resolution, start
    assert scene.free_space.contains(start).all()


def test_default_start_is_camera_height_above_the_floor_near_the_centre(tmp_path: Path) -> None:
    path = write_mesh(tmp_path / 'room.ply', box_mesh((-1, 2, 0), (5, 6, 3)))
    scene = load_mesh_scene(path, free_space_resolution=0.2)
    assert_ground_start(scene, centre=(2.0, 4.0), floor=0.0)
    np.testing.assert_allclose(scene.start_pose.rotation, camera_pose(np.zeros(3), yaw=0.0).rotation)
    assert scene.free_space.contains(scene.start_pose.position).all()
    assert (scene.name, scene.seed, scene.rooms, scene.doors) == ('room', None, (), ())


def test_default_start_in_a_wall_moves_to_the_nearest_clear_voxel(tmp_path: Path) -> None:
    scene = load_mesh_scene(divided_room(tmp_path))  # the centre (2, 1, 1) is on the dividing wall
    start = scene.start_pose.position
    assert abs(start[0] - 2.0) == pytest.approx(0.15)
    assert scene.free_space.contains(start).all()


# --- errors ---------------------------------------------------------------------------


def test_unsupported_extension_is_refused(tmp_path: Path) -> None:
    path = write_mesh(tmp_path / 'room.stl', box_mesh((0, 0, 0), (1, 1, 1)).compute_triangle_normals())
    with pytest.raises(SceneError, match=r"'.*room\.stl' has an unsupported format; use \.ply, \.obj"):
        load_mesh_scene(path)


def test_missing_file_is_refused(tmp_path: Path) -> None:
    with pytest.raises(SceneError, match=r"'.*nothing\.glb' does not exist"):
        load_mesh_scene(tmp_path / 'nothing.glb')


def test_folder_is_refused(tmp_path: Path) -> None:
    (tmp_path / 'scene.ply').mkdir()
    with pytest.raises(SceneError, match=r"'.*scene\.ply' is not a file"):
        load_mesh_scene(tmp_path / 'scene.ply')


@pytest.mark.parametrize(('name', 'content'), [
    ('points.ply', 'ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\n'
                   'element face 0\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n'),
    ('garbage.obj', 'this is not a mesh\n'),
    ('empty.glb', ''),
])
def test_mesh_without_triangles_is_refused(tmp_path: Path, name: str, content: str) -> None:
    (tmp_path / name).write_text(content)
    with pytest.raises(SceneError, match=rf"Cannot read mesh file '.*{name}': it holds no triangles\."):
        load_mesh_scene(tmp_path / name)


def test_obj_quads_are_triangulated_where_open3d_would_drop_them(tmp_path: Path) -> None:
    corners = box_corners((0, 0, 0), (2, 2, 2))
    lines = [f'v {x} {y} {z}' for x, y, z in corners] + ['f 1 2 4 3', 'f 5 6 8 7']
    lines += [f'f {a + 1} {b + 1} {c + 1}' for a, b, c in BOX_FACES['walls']]
    (tmp_path / 'quads.obj').write_text('\n'.join(lines) + '\n')
    scene = load_mesh_scene(tmp_path / 'quads.obj', free_space_resolution=0.25)
    assert len(scene.mesh.triangles) == 12
    assert scene.notes[0].endswith("quads.obj': 2 polygons triangulated.")
    cast(scene, np.array([[1.0, 1.0, 1.0]] * 2), np.array([[0.0, 0.0, -1.0], [0.0, 0.0, 1.0]]))  # floor and ceiling


def test_invalid_up_axis_is_refused(tmp_path: Path) -> None:
    with pytest.raises(SceneError, match=r"up_axis 'up' is not one of"):
        load_mesh_scene(write_mesh(tmp_path / 'room.ply', box_mesh((0, 0, 0), (1, 1, 1))), up_axis='up')


@pytest.mark.parametrize(('start', 'reason'), [
    ((9.0, 1.0, 1.0), 'outside the free-space grid'), ((2.0, 1.0, 1.0), 'within 0.05 m of the surface'),
])
def test_start_position_not_in_free_space_is_refused(tmp_path: Path, start: tuple[float, ...], reason: str) -> None:
    message = rf'Start position \(.*\) of mesh file .* is not in free space: it .*{reason}'
    with pytest.raises(SceneError, match=message):
        load_mesh_scene(divided_room(tmp_path), start_position=np.array(start))
