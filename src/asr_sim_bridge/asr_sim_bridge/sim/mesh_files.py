"""Scenes from mesh files: Replica PLY (vertex colours), Habitat OBJ/GLB/GLTF (textures).

Open3D 0.19 notes, checked by the tests:

* ``read_triangle_mesh(..., enable_post_processing=False)`` reads OBJ and GLB/GLTF
  through Assimp with node transforms baked into the vertices. It keeps
  ``triangle_uvs`` (3 per triangle), ``triangle_material_ids`` and ``textures``
  (indexed by material id) and adds an empty texture for Assimp's default
  material (for OBJ it is material 0, so the OBJ's own materials start at 1).
* The textures come flipped vertically (row 0 is the image bottom) and the uvs
  are in the OpenGL convention (v up; glTF's v down is converted), so texel
  row = v * height with no further flip.
* ``numpy.asarray`` of an empty ``o3d.geometry.Image`` aborts the process, so
  every texture is checked with ``is_empty()`` first.
* Uvs, vertex colours and normals are appended only for the Assimp sub-meshes
  that have them; a mix (a textured floor, untextured walls) leaves them short
  and misaligned, so ``read_mesh`` realigns the uvs (or drops what it cannot).
* Faces that are not triangles (OBJ quads) are dropped by the Assimp reader, with
  or without post-processing, so ``read_mesh`` refuses such an OBJ. PLY polygons
  (Replica ships quads) are triangulated by Open3D's own PLY reader.
* Material base colours (Kd, baseColorFactor) are not used: untextured materials
  fall back to vertex colours or a constant grey.
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np
import open3d as o3d
from scipy import ndimage

from asr_common.errors import SceneError
from asr_common.geometry import camera_pose
from asr_sim_bridge.sim.scene import FreeSpace, Scene, SurfaceColour

SUPPORTED_SUFFIXES = ('.ply', '.obj', '.glb', '.gltf')
DEFAULT_GREY = (0.5, 0.5, 0.5)
MAX_VOXELS = 100_000_000  # 400 MB of float32 clearance; a finer grid is a mistake
_DISTANCE_BATCH = 1 << 20  # points per RaycastingScene.compute_distance call
_WALL_MARGIN = 1e-4  # of a voxel: a wall lying exactly on a voxel face still blocks

# Rotations taking the named axis of the file to world +z (all proper, det = +1).
_UP_ROTATIONS = {
    'z': np.eye(3),
    '-z': np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]),
    'y': np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]),
    '-y': np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]]),
    'x': np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]),
    '-x': np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]),
}


def up_rotation(up_axis: str) -> np.ndarray:
    """The rotation (3, 3) that turns the file's ``up_axis`` into world +z."""
    try:
        return _UP_ROTATIONS[up_axis].copy()
    except (KeyError, TypeError):
        raise SceneError(
            f"up_axis {up_axis!r} is not one of {', '.join(repr(a) for a in _UP_ROTATIONS)}.") from None


def _interpolate(corners: np.ndarray, uvs: np.ndarray) -> np.ndarray:
    """Values (N, C) at hits from corner values (N, 3, C) and Open3D primitive uvs:
    hit = (1-u-v) v0 + u v1 + v v2."""
    uvs = np.asarray(uvs, dtype=np.float32).reshape(-1, 2)
    weights = np.column_stack((1.0 - uvs[:, 0] - uvs[:, 1], uvs[:, 0], uvs[:, 1]))
    return np.einsum('nk,nkc->nc', weights, corners)


def _triangle_ids(triangles: np.ndarray) -> np.ndarray:
    """Triangle ids as an index array (Open3D hands out uint32)."""
    return np.asarray(triangles).astype(np.intp, copy=False).ravel()


class ConstantColour(NamedTuple):
    """One colour everywhere: the fallback for meshes without colours or textures."""

    rgb: tuple[float, float, float] = DEFAULT_GREY

    def __call__(self, triangles: np.ndarray, uvs: np.ndarray, points: np.ndarray, normals: np.ndarray) -> np.ndarray:
        return np.full((len(_triangle_ids(triangles)), 3), self.rgb, dtype=np.float32)


class VertexColours(NamedTuple):
    """Vertex colours interpolated at the hit (Replica PLY)."""

    triangles: np.ndarray  # int (M, 3) vertex ids
    colours: np.ndarray  # float32 (V, 3) in [0, 1]

    @classmethod
    def from_mesh(cls, mesh: o3d.geometry.TriangleMesh) -> VertexColours:
        return cls(np.asarray(mesh.triangles, dtype=np.int64),
                   np.clip(np.asarray(mesh.vertex_colors, dtype=np.float32), 0.0, 1.0))

    def __call__(self, triangles: np.ndarray, uvs: np.ndarray, points: np.ndarray, normals: np.ndarray) -> np.ndarray:
        corners = np.take(self.triangles, _triangle_ids(triangles), axis=0, mode='clip')  # (N, 3)
        colours = np.take(self.colours, corners, axis=0, mode='clip')  # (N, 3, 3)
        return np.clip(_interpolate(colours, uvs), 0.0, 1.0)


def _rgb8(image: o3d.geometry.Image) -> np.ndarray:
    """A non-empty Open3D image as (H, W, 3) uint8."""
    pixels = np.asarray(image)
    if pixels.ndim == 2:
        pixels = pixels[:, :, None]
    pixels = pixels[:, :, :3] if pixels.shape[2] >= 3 else np.repeat(pixels[:, :, :1], 3, axis=2)
    if pixels.dtype == np.uint8:
        return np.ascontiguousarray(pixels)
    if pixels.dtype == np.uint16:
        return (pixels >> 8).astype(np.uint8)
    return np.round(np.clip(pixels.astype(np.float32), 0.0, 1.0) * 255.0).astype(np.uint8)


class _PackedTextures(NamedTuple):
    """All usable textures in one flat texel array, so a lookup is one gather."""

    slots: np.ndarray  # int (materials,): texture slot of each material, -1 for none
    texels: np.ndarray  # uint32 (sum of H * W,): RGBA bytes of each texel, bottom row first
    offsets: np.ndarray  # int (slots,) first texel of each slot
    widths: np.ndarray  # int (slots,)
    heights: np.ndarray  # int (slots,)


def _pack_textures(textures: list[o3d.geometry.Image]) -> _PackedTextures:
    slots = np.full(len(textures), -1, dtype=np.int64)
    images: list[np.ndarray] = []
    for material, texture in enumerate(textures):
        if not texture.is_empty():  # np.asarray of an empty image aborts the process
            slots[material] = len(images)
            rgb = _rgb8(texture)
            images.append(np.concatenate([rgb, np.full(rgb.shape[:2] + (1,), 255, np.uint8)], axis=2))
    sizes = np.array([image.shape[:2] for image in images], dtype=np.int64).reshape(-1, 2)
    counts = sizes[:, 0] * sizes[:, 1]
    index = np.int32 if counts.sum() < np.iinfo(np.int32).max else np.int64  # int32 gathers are faster
    texels = np.concatenate([image.reshape(-1, 4) for image in images]) if images else np.zeros((0, 4), np.uint8)
    offsets = np.concatenate(([0], np.cumsum(counts)[:-1]))
    return _PackedTextures(slots, texels.view(np.uint32).ravel(), offsets.astype(index),
                           sizes[:, 1].astype(index), sizes[:, 0].astype(index))


class TexturedMaterials(NamedTuple):
    """Bilinear, repeating texture lookup per material (Habitat OBJ/GLB); ``fallback`` elsewhere."""

    corner_uvs: np.ndarray  # float32 (M, 3, 2) texture uvs of each triangle corner, v up
    triangle_slots: np.ndarray  # int (M,) texture slot of each triangle, -1 for untextured
    textures: _PackedTextures
    fallback: SurfaceColour

    @classmethod
    def from_mesh(cls, mesh: o3d.geometry.TriangleMesh, *, fallback: SurfaceColour) -> TexturedMaterials:
        count = len(mesh.triangles)
        packed = _pack_textures(list(mesh.textures))
        materials = np.asarray(mesh.triangle_material_ids, dtype=np.int64)
        if len(materials) != count:
            materials = np.zeros(count, dtype=np.int64)
        known = (materials >= 0) & (materials < len(packed.slots))
        slots = np.full(count, -1, dtype=np.int64)
        slots[known] = packed.slots[materials[known]]
        corner_uvs = np.nan_to_num(np.asarray(mesh.triangle_uvs, dtype=np.float32).reshape(count, 3, 2))
        return cls(corner_uvs, slots, packed, fallback)

    def __call__(self, triangles: np.ndarray, uvs: np.ndarray, points: np.ndarray, normals: np.ndarray) -> np.ndarray:
        ids, uvs = _triangle_ids(triangles), np.asarray(uvs)
        slots = np.take(self.triangle_slots, ids, mode='clip')
        rest = slots < 0
        if not rest.any():
            return self._textured(ids, uvs, slots)
        if rest.all():
            return self.fallback(ids, uvs, points, normals)
        # Texturing every hit and patching the few others beats splitting the arrays.
        out = self._textured(ids, uvs, np.maximum(slots, 0))
        out[rest] = self.fallback(ids[rest], uvs[rest], _subset(points, rest), _subset(normals, rest))
        return out

    def _textured(self, ids: np.ndarray, uvs: np.ndarray, slots: np.ndarray) -> np.ndarray:
        """Texture colour at the hits, all on textured triangles."""
        corners = np.take(self.corner_uvs, ids, axis=0, mode='clip')  # (N, 3, 2)
        return _bilinear(self.textures, slots, _interpolate(corners, uvs))


def _subset(values: np.ndarray | None, mask: np.ndarray) -> np.ndarray | None:
    return None if values is None else np.asarray(values)[mask]


def _wrap(coordinate: np.ndarray, size: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The two texels (repeating) either side of a texture coordinate, and the weight of the second."""
    x = (coordinate - np.floor(coordinate)) * size.astype(np.float32) - np.float32(0.5)
    first = np.floor(x)
    weight = x - first
    low = first.astype(size.dtype)
    low = np.where(low < 0, size - 1, low)
    high = np.where(low >= size - 1, 0, low + 1)
    return low, high, weight


def _bilinear(packed: _PackedTextures, slots: np.ndarray, st: np.ndarray) -> np.ndarray:
    """Bilinear, repeating lookup of texture coordinates ``st`` (v up) in each hit's texture slot."""
    width, height, offset = packed.widths[slots], packed.heights[slots], packed.offsets[slots]
    x0, x1, fx = _wrap(st[:, 0], width)
    y0, y1, fy = _wrap(st[:, 1], height)  # Open3D stores textures bottom row first: row = v * height
    row0, row1 = offset + y0 * width, offset + y1 * width

    def texel(index: np.ndarray, weight: np.ndarray) -> np.ndarray:
        rgba = np.take(packed.texels, index, mode='clip').view(np.uint8).reshape(-1, 4)
        return rgba[:, :3] * weight[:, None]

    gx, gy = 1.0 - fx, 1.0 - fy
    colour = texel(row0 + x0, gx * gy) + texel(row0 + x1, fx * gy) + texel(row1 + x0, gx * fy)
    colour += texel(row1 + x1, fx * fy)
    return colour * np.float32(1.0 / 255.0)


def surface_colour(mesh: o3d.geometry.TriangleMesh) -> SurfaceColour:
    """The colour provider a mesh supports: textures, else vertex colours, else grey."""
    plain: SurfaceColour = VertexColours.from_mesh(mesh) if mesh.has_vertex_colors() else ConstantColour()
    has_uvs = len(mesh.triangle_uvs) == 3 * len(mesh.triangles)
    if has_uvs and any(not texture.is_empty() for texture in mesh.textures):
        return TexturedMaterials.from_mesh(mesh, fallback=plain)
    return plain


def read_mesh(path: Path) -> o3d.geometry.TriangleMesh:
    """Read a PLY, OBJ, GLB or GLTF triangle mesh; raise ConfigError when it is unusable."""
    if path.suffix.lower() not in SUPPORTED_SUFFIXES:
        raise SceneError(f"Mesh file '{path}' has an unsupported format; use .ply, .obj, .glb or .gltf.")
    if not path.exists():
        raise SceneError(f"Mesh file '{path}' does not exist.")
    if not path.is_file():
        raise SceneError(f"Mesh file '{path}' is not a file.")
    try:
        with path.open('rb'):
            pass
        mesh = o3d.io.read_triangle_mesh(str(path), enable_post_processing=False)
        faces = _obj_face_count(path) if path.suffix.lower() == '.obj' else len(mesh.triangles)
    except (OSError, RuntimeError) as error:
        raise SceneError(f"Cannot read mesh file '{path}': {getattr(error, 'strerror', None) or error}.") from None
    if len(mesh.triangles) == 0:
        raise SceneError(f"Cannot read mesh file '{path}': it holds no triangles.")
    if faces > len(mesh.triangles):
        raise SceneError(f"Cannot read mesh file '{path}': Open3D drops {faces - len(mesh.triangles)} of its "
                          f"{faces} faces, those that are not triangles; triangulate it first.")
    if not np.isfinite(np.asarray(mesh.vertices)).all():
        raise SceneError(f"Cannot read mesh file '{path}': it holds non-finite vertex coordinates.")
    _make_consistent(mesh)
    return mesh


def _obj_face_count(path: Path) -> int:
    """Number of face lines of an OBJ file, read in chunks (Habitat OBJs are large)."""
    count, tail = 0, b'\n'
    with path.open('rb') as stream:
        while chunk := stream.read(1 << 24):
            block = tail + chunk
            count += block.count(b'\nf ') + block.count(b'\nf\t')
            tail = block[-2:]
    return count


def _make_consistent(mesh: o3d.geometry.TriangleMesh) -> None:
    """Give the Assimp mesh's attributes one entry per vertex or triangle corner, or none.

    Open3D appends uvs, colours and normals only for the Assimp sub-meshes that have
    them, so a mix leaves them short and misaligned.
    """
    vertex_count, triangle_count = len(mesh.vertices), len(mesh.triangles)
    if len(mesh.vertex_colors) not in (0, vertex_count):
        mesh.vertex_colors = o3d.utility.Vector3dVector()
    if len(mesh.vertex_normals) not in (0, vertex_count):
        mesh.vertex_normals = o3d.utility.Vector3dVector()
    if len(mesh.triangle_uvs) not in (0, 3 * triangle_count):
        uvs = _aligned_uvs(mesh)
        mesh.triangle_uvs = o3d.utility.Vector2dVector(uvs if uvs is not None else np.zeros((0, 2)))


def _aligned_uvs(mesh: o3d.geometry.TriangleMesh) -> np.ndarray | None:
    """Uvs (3M, 2) for all triangles, given uvs only for the textured sub-meshes; None if ambiguous.

    The uvs are taken to belong, in order, to the triangles whose material has a
    texture, when the counts agree.
    """
    materials = np.asarray(mesh.triangle_material_ids, dtype=np.int64)
    if len(materials) != len(mesh.triangles):
        return None
    textured_materials = np.array([not texture.is_empty() for texture in mesh.textures] + [False])
    textured = textured_materials[np.clip(materials, -1, len(textured_materials) - 1)]
    given = np.asarray(mesh.triangle_uvs).reshape(-1, 3, 2)
    if int(textured.sum()) != len(given):
        return None
    uvs = np.zeros((len(materials), 3, 2))
    uvs[textured] = given
    return uvs.reshape(-1, 2)


class _Grid(NamedTuple):
    origin: np.ndarray  # corner of voxel (0, 0, 0): the low corner of the mesh bounds
    resolution: float
    shape: tuple[int, int, int]
    middle: np.ndarray  # centre of the mesh bounds


def _grid(mesh: o3d.geometry.TriangleMesh, *, resolution: float, name: str) -> _Grid:
    """The voxel grid over the mesh bounds."""
    if not (np.isfinite(resolution) and resolution > 0.0):
        raise SceneError(f'free_space_resolution must be a positive number of metres, not {resolution!r}.')
    vertices = np.asarray(mesh.vertices)
    low, high = vertices.min(axis=0), vertices.max(axis=0)
    shape = tuple(int(n) for n in np.maximum(1, np.ceil((high - low) / resolution - 1e-9)))
    if int(np.prod(shape, dtype=np.int64)) > MAX_VOXELS:
        raise SceneError(f"free_space_resolution {resolution} m gives {shape[0]}x{shape[1]}x{shape[2]} voxels "
                          f"for '{name}'; use a coarser resolution.")
    return _Grid(low.astype(float), float(resolution), shape, (low + high) / 2.0)


def _clearance(mesh: o3d.geometry.TriangleMesh, grid: _Grid) -> np.ndarray:
    """Distance (nx, ny, nz) from each voxel centre to the surface, in batches."""
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(np.asarray(mesh.vertices, dtype=np.float32)),
                        o3d.core.Tensor(np.asarray(mesh.triangles, dtype=np.uint32)))
    nx, ny, nz = grid.shape
    centre = [grid.origin[axis] + (np.arange(n) + 0.5) * grid.resolution for axis, n in enumerate(grid.shape)]
    clearance = np.empty(grid.shape, dtype=np.float32)
    step = max(1, _DISTANCE_BATCH // (ny * nz))
    for first in range(0, nx, step):
        xs = centre[0][first:first + step]
        points = np.stack(np.meshgrid(xs, centre[1], centre[2], indexing='ij'), axis=-1).reshape(-1, 3)
        distance = scene.compute_distance(o3d.core.Tensor(points.astype(np.float32))).numpy()
        clearance[first:first + len(xs)] = distance.reshape(len(xs), ny, nz)
    return clearance


def _default_start(clear: np.ndarray, grid: _Grid, *, name: str) -> np.ndarray:
    """The centre of the bounds, or the nearest voxel centre clear of the surface."""
    middle = grid.middle
    index = np.minimum(np.floor((middle - grid.origin) / grid.resolution).astype(np.int64), np.array(grid.shape) - 1)
    if clear[tuple(index)]:
        return middle
    candidates = np.argwhere(clear)
    if len(candidates) == 0:
        raise SceneError(f"Mesh file '{name}' has no free space at resolution {grid.resolution} m.")
    centres = grid.origin + (candidates + 0.5) * grid.resolution
    return centres[np.argmin(np.linalg.norm(centres - middle, axis=1))]


def _start_index(start: np.ndarray, clear: np.ndarray, grid: _Grid, *, name: str) -> tuple[int, int, int]:
    """The voxel of a start position, which must be clear of the surface."""
    where = f"Start position ({start[0]:g}, {start[1]:g}, {start[2]:g}) of mesh file '{name}'"
    index = np.floor((start - grid.origin) / grid.resolution).astype(np.int64)
    if np.any(index < 0) or np.any(index >= np.array(grid.shape)):
        raise SceneError(f'{where} is not in free space: it lies outside the mesh bounds.')
    if not clear[tuple(index)]:
        raise SceneError(f'{where} is not in free space: it is within {grid.resolution / 2:g} m of the surface.')
    return tuple(int(i) for i in index)


def estimate_free_space(mesh: o3d.geometry.TriangleMesh, *, resolution: float,
                        start_position: np.ndarray | None = None, name: str = 'mesh') -> tuple[FreeSpace, np.ndarray]:
    """Voxels clear of the surface by resolution/2 and 6-connected to the start; and the start used.

    Estimated (``exact=False``): holes in the mesh let free space leak, and the grid
    ends at the mesh bounds.
    """
    grid = _grid(mesh, resolution=resolution, name=name)
    clear = _clearance(mesh, grid) > grid.resolution * (0.5 + _WALL_MARGIN)
    if start_position is None:
        start = _default_start(clear, grid, name=name)
    else:
        start = np.asarray(start_position, dtype=float).ravel()
        if start.shape != (3,) or not np.isfinite(start).all():
            raise SceneError(f'start_position must be three finite numbers (x, y, z), not {start_position!r}.')
    index = _start_index(start, clear, grid, name=name)
    labels, _ = ndimage.label(clear, structure=ndimage.generate_binary_structure(3, 1))
    free = labels == labels[index]
    return FreeSpace(origin=grid.origin, resolution=grid.resolution, free=free, exact=False), start


def load_mesh_scene(path: str | Path, *, up_axis: str = 'z', start_position: np.ndarray | None = None,
                    free_space_resolution: float = 0.1) -> Scene:
    """A scene from a mesh file, turned so ``up_axis`` is world +z, with estimated free space.

    ``start_position`` is in world coordinates (after the turn); by default it is the
    centre of the mesh bounds, or the nearest voxel clear of the surface.
    """
    path = Path(path)
    rotation = up_rotation(up_axis)
    mesh = read_mesh(path)
    if up_axis != 'z':
        mesh.rotate(rotation, center=np.zeros(3))
    free_space, start = estimate_free_space(mesh, resolution=free_space_resolution,
                                            start_position=start_position, name=str(path))
    return Scene(name=path.stem, seed=None, mesh=mesh, colour=surface_colour(mesh), free_space=free_space,
                 start_pose=camera_pose(start, yaw=0.0), rooms=(), doors=())
