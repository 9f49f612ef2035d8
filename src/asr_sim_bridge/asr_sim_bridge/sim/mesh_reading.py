"""Reading third-party mesh files as they come, and repairing what ray casting cannot use.

Readers (Open3D 0.19, trimesh 5.2; behaviour checked by the tests):

* PLY, GLB and GLTF go through Open3D (``enable_post_processing=False``): its PLY reader
  triangulates polygons (Replica ships quads), and Assimp bakes glTF node transforms
  into the vertices. Assimp keeps ``triangle_uvs`` (3 per triangle), material ids and
  textures (bottom row first, uvs v up) and adds an empty texture for its default material.
* OBJ goes through trimesh: Open3D's Assimp reader drops every face that is not a
  triangle. trimesh triangulates quads and n-gons as fans (concave ones are ear-clipped
  first, ``obj_polygons``), skips faces of one or two vertices and reads the MTL
  materials, one geometry per material; an untextured material (its texture file
  missing, or none named) is drawn in its ``Kd`` colour, read here from the MTL.
* Uvs, vertex colours and normals are appended by Assimp only for the sub-meshes that
  have them; a mix leaves them short and misaligned, so they are realigned or dropped.

``repair`` then drops faces with a non-finite corner, fewer than three distinct
vertices or zero area, merges duplicate vertices and removes unreferenced ones, and
says what it did in one line.
"""

from __future__ import annotations

import io
import re
from pathlib import Path
from typing import NamedTuple

import numpy as np
import open3d as o3d

from asr_common.errors import SceneError
from asr_sim_bridge.sim.obj_polygons import POLYGON_FACE, Retriangulated, triangulate_concave_polygons

SUPPORTED_SUFFIXES = ('.ply', '.obj', '.glb', '.gltf')
_ZERO_AREA = 1e-12  # of the squared bounding-box diagonal: below it a face has no area to hit
_LINE_FACE = re.compile(rb'^f(?:[ \t]+\S+){1,2}[ \t]*\r?$', re.MULTILINE)
_MTLLIB = re.compile(rb'^mtllib[ \t]+(.+?)[ \t]*\r?$', re.MULTILINE)
_TEXTURE_MAP = re.compile(r'^\s*map_Kd\s+(?:-\S+\s+\S+\s+)*(.+?)\s*$', re.MULTILINE)
_NEW_MATERIAL = re.compile(r'^[ \t]*newmtl[ \t]+(.+?)[ \t]*\r?$', re.MULTILINE)
_DIFFUSE = re.compile(r'^[ \t]*Kd[ \t]+(\S+)[ \t]+(\S+)[ \t]+(\S+)', re.MULTILINE)


class MeshRepairs(NamedTuple):
    """What reading and repairing a mesh file changed, counted."""

    polygons: int = 0  # OBJ faces of four or more vertices, triangulated
    concave_polygons: int = 0  # of those, the concave ones, triangulated by ear clipping (the others as fans)
    line_faces: int = 0  # OBJ faces of one or two vertices, skipped
    non_finite: int = 0  # triangles with a NaN or infinite corner, dropped
    degenerate: int = 0  # triangles with fewer than three distinct vertices, dropped
    zero_area: int = 0  # triangles of three distinct but collinear vertices, dropped
    duplicate_vertices: int = 0  # merged into the first vertex at the same position
    unreferenced_vertices: int = 0  # removed
    missing_textures: tuple[str, ...] = ()  # texture files the materials name that do not exist

    def describe(self, name: str) -> str:
        """One log line: what was repaired in mesh file ``name``, or that nothing was."""
        polygons = 'polygons triangulated' + (f' ({self.concave_polygons} concave, by ear clipping)'
                                              if self.concave_polygons else '')
        counts = [(self.polygons, polygons), (self.line_faces, 'faces of fewer than 3 vertices skipped'),
                  (self.non_finite, 'faces with non-finite corners dropped'),
                  (self.degenerate, 'faces with fewer than 3 distinct vertices dropped'),
                  (self.zero_area, 'zero-area faces dropped'),
                  (self.duplicate_vertices, 'duplicate vertices merged'),
                  (self.unreferenced_vertices, 'unreferenced vertices removed')]
        parts = [f'{count} {what}' for count, what in counts if count]
        if self.missing_textures:
            parts.append(f"{len(self.missing_textures)} missing texture files drawn untextured "
                         f"({', '.join(self.missing_textures[:3])}{', ...' if len(self.missing_textures) > 3 else ''})")
        return f"Mesh file '{name}': {'; '.join(parts)}." if parts else f"Mesh file '{name}' needed no repairs."


def read_mesh(path: Path) -> tuple[o3d.geometry.TriangleMesh, MeshRepairs]:
    """Read and repair a PLY, OBJ, GLB or GLTF triangle mesh; SceneError when it is unusable."""
    if path.suffix.lower() not in SUPPORTED_SUFFIXES:
        raise SceneError(f"Mesh file '{path}' has an unsupported format; use .ply, .obj, .glb or .gltf.")
    if not path.exists():
        raise SceneError(f"Mesh file '{path}' does not exist.")
    if not path.is_file():
        raise SceneError(f"Mesh file '{path}' is not a file.")
    try:
        with path.open('rb'):
            pass
        if path.suffix.lower() == '.obj':
            mesh, found = _read_obj(path)
        else:
            mesh, found = o3d.io.read_triangle_mesh(str(path), enable_post_processing=False), MeshRepairs()
            _make_consistent(mesh)
    except Exception as error:  # noqa: BLE001 - whatever a third-party reader raises on a bad file is one sentence
        raise SceneError(f"Cannot read mesh file '{path}': {getattr(error, 'strerror', None) or error}.") from None
    if len(mesh.triangles) == 0:
        raise SceneError(f"Cannot read mesh file '{path}': it holds no triangles.")
    repairs = repair(mesh)._replace(polygons=found.polygons, concave_polygons=found.concave_polygons,
                                    line_faces=found.line_faces, missing_textures=found.missing_textures)
    if len(mesh.triangles) == 0:
        raise SceneError(f"Cannot read mesh file '{path}': none of its {_faces(repairs)} faces has an area.")
    return mesh, repairs


def _faces(repairs: MeshRepairs) -> int:
    return repairs.non_finite + repairs.degenerate + repairs.zero_area


def repair(mesh: o3d.geometry.TriangleMesh) -> MeshRepairs:
    """Drop unusable triangles and vertices in place (keeping the per-triangle uvs and materials aligned)."""
    vertices = np.asarray(mesh.vertices)
    triangles = np.asarray(mesh.triangles)
    finite_vertex = np.isfinite(vertices).all(axis=1)
    finite = finite_vertex[triangles].all(axis=1)
    _keep_triangles(mesh, finite)
    before = len(mesh.vertices)
    mesh.remove_duplicated_vertices()
    duplicates = before - len(mesh.vertices)
    triangles = np.asarray(mesh.triangles)
    distinct = (triangles[:, 0] != triangles[:, 1]) & (triangles[:, 1] != triangles[:, 2]) & (
        triangles[:, 0] != triangles[:, 2])
    _keep_triangles(mesh, distinct)
    vertices, triangles = np.asarray(mesh.vertices), np.asarray(mesh.triangles)
    corners = vertices[triangles]
    doubled_area = np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1)
    finite_points = vertices[np.isfinite(vertices).all(axis=1)]
    diagonal = float(np.linalg.norm(np.ptp(finite_points, axis=0))) if len(finite_points) else 0.0
    with_area = doubled_area > _ZERO_AREA * diagonal ** 2
    _keep_triangles(mesh, with_area)
    before = len(mesh.vertices)
    mesh.remove_unreferenced_vertices()
    return MeshRepairs(non_finite=int((~finite).sum()), degenerate=int((~distinct).sum()),
                       zero_area=int((~with_area).sum()), duplicate_vertices=duplicates,
                       unreferenced_vertices=before - len(mesh.vertices))


def _keep_triangles(mesh: o3d.geometry.TriangleMesh, keep: np.ndarray) -> None:
    """Keep the triangles where ``keep`` is set, with their normals, uvs and material ids."""
    if keep.all():
        return
    count = len(mesh.triangles)
    mesh.triangles = o3d.utility.Vector3iVector(np.asarray(mesh.triangles)[keep])
    if len(mesh.triangle_normals) == count:
        mesh.triangle_normals = o3d.utility.Vector3dVector(np.asarray(mesh.triangle_normals)[keep])
    if len(mesh.triangle_uvs) == 3 * count:
        uvs = np.asarray(mesh.triangle_uvs).reshape(count, 3, 2)[keep]
        mesh.triangle_uvs = o3d.utility.Vector2dVector(uvs.reshape(-1, 2))
    if len(mesh.triangle_material_ids) == count:
        mesh.triangle_material_ids = o3d.utility.IntVector(np.asarray(mesh.triangle_material_ids)[keep])


class _ObjScan(NamedTuple):
    polygons: int
    line_faces: int
    material_libraries: tuple[str, ...]


def _scan_obj(path: Path) -> _ObjScan:
    """Count the OBJ's polygon and line faces and name its MTL files, reading whole lines in chunks."""
    polygons, line_faces, libraries, rest = 0, 0, [], b''
    with path.open('rb') as stream:
        while True:
            chunk = stream.read(1 << 24)
            block = rest + chunk
            if chunk:
                cut = block.rfind(b'\n') + 1
                block, rest = block[:cut], block[cut:]
            polygons += len(POLYGON_FACE.findall(block))
            line_faces += len(_LINE_FACE.findall(block))
            libraries += [name.decode('utf-8', 'replace') for name in _MTLLIB.findall(block)]
            if not chunk:
                return _ObjScan(polygons, line_faces, tuple(libraries))


class _Materials(NamedTuple):
    missing_textures: tuple[str, ...]  # texture files the materials name that do not exist
    base_colours: dict[str, tuple[float, float, float]]  # each material's Kd, where it gives one


def _read_materials(path: Path, libraries: tuple[str, ...]) -> _Materials:
    """What the OBJ's MTL files say that trimesh does not: missing textures (relative to their MTL) and Kd."""
    missing, colours = [], {}
    for library in libraries:
        mtl = path.parent / library
        if mtl.is_file():
            text = mtl.read_text(encoding='utf-8', errors='replace')
            missing += [name for name in _TEXTURE_MAP.findall(text) if not (mtl.parent / name).is_file()]
            colours.update(_base_colours(text))
    return _Materials(tuple(dict.fromkeys(missing)), colours)


def _base_colours(mtl: str) -> dict[str, tuple[float, float, float]]:
    """Each material's diffuse colour (``Kd``) in [0, 1], for the materials of MTL text that give a readable one."""
    names = list(_NEW_MATERIAL.finditer(mtl))
    colours = {}
    for name, following in zip(names, [*names[1:], None]):
        diffuse = _DIFFUSE.search(mtl, name.end(), following.start() if following else len(mtl))
        try:
            rgb = np.clip([float(value) for value in diffuse.groups()], 0.0, 1.0) if diffuse else None
        except ValueError:
            rgb = None
        if rgb is not None and np.isfinite(rgb).all():
            colours[name.group(1)] = tuple(float(value) for value in rgb)
    return colours


def _read_obj(path: Path) -> tuple[o3d.geometry.TriangleMesh, MeshRepairs]:
    """An OBJ through trimesh, as one Open3D mesh with a material (and texture slot) per trimesh geometry."""
    import trimesh  # noqa: PLC0415 (only OBJ scenes pay for its import)

    scan = _scan_obj(path)
    retriangulated = triangulate_concave_polygons(path.read_bytes()) if scan.polygons else Retriangulated(None, 0)
    # maintain_order=False: a vertex with several uvs (a seam) becomes one vertex per uv; with True,
    # trimesh drops every uv of a file that has such a vertex (most exported files do).
    source = str(path) if retriangulated.text is None else io.BytesIO(retriangulated.text)
    loaded = trimesh.load(source, file_type='obj', process=False, maintain_order=False,
                          resolver=trimesh.resolvers.FilePathResolver(str(path)))  # the MTL and textures beside it
    parts = loaded.dump(concatenate=False) if isinstance(loaded, trimesh.Scene) else [loaded]
    parts = [part for part in parts if isinstance(part, trimesh.Trimesh) and len(part.faces)]
    materials = _read_materials(path, scan.material_libraries)
    found = MeshRepairs(polygons=scan.polygons, concave_polygons=retriangulated.concave, line_faces=scan.line_faces,
                        missing_textures=materials.missing_textures)
    return _open3d_mesh(parts, base_colours=materials.base_colours), found


def _open3d_mesh(parts: list, *, base_colours: dict[str, tuple[float, float, float]]) -> o3d.geometry.TriangleMesh:
    """One Open3D mesh of trimesh geometries: triangle uvs, a material id and a texture (or none) per part.

    An untextured material with a ``Kd`` gets a texture of one texel of that colour: a
    material's colour per triangle, which vertex colours would smear across the corners
    that the repair merges.
    """
    mesh = o3d.geometry.TriangleMesh()
    if not parts:
        return mesh
    offsets = np.cumsum([0] + [len(part.vertices) for part in parts])
    mesh.vertices = o3d.utility.Vector3dVector(np.concatenate([np.asarray(part.vertices, float) for part in parts]))
    mesh.triangles = o3d.utility.Vector3iVector(
        np.concatenate([np.asarray(part.faces, np.int64) + offset for part, offset in zip(parts, offsets)]))
    textures, uvs = zip(*(_texture_and_uvs(part, base_colours) for part in parts))
    if any(not texture.is_empty() for texture in textures):
        mesh.triangle_uvs = o3d.utility.Vector2dVector(np.concatenate(uvs))
        mesh.triangle_material_ids = o3d.utility.IntVector(
            np.concatenate([np.full(len(part.faces), k, np.int32) for k, part in enumerate(parts)]))
        mesh.textures = list(textures)
    colours = [_vertex_colours(part) for part in parts]
    if any(colour is not None for colour in colours):
        mesh.vertex_colors = o3d.utility.Vector3dVector(np.concatenate([
            np.full((len(part.vertices), 3), 0.5) if colour is None else colour
            for part, colour in zip(parts, colours)]))
    return mesh


def _texture_and_uvs(part, base_colours: dict[str, tuple[float, float, float]]) -> tuple[o3d.geometry.Image,
                                                                                          np.ndarray]:
    """The part's texture as Open3D stores it (bottom row first) and its corner uvs (3 per face, v up)."""
    corners = np.zeros((3 * len(part.faces), 2))
    visual = part.visual
    material = getattr(visual, 'material', None)
    image = getattr(material, 'image', None)
    uv = getattr(visual, 'uv', None)
    if image is None or uv is None or len(uv) != len(part.vertices):
        colour = base_colours.get(getattr(material, 'name', None))  # vertex-coloured parts have no material
        if colour is None:
            return o3d.geometry.Image(), corners
        texel = np.round(np.array(colour) * 255).astype(np.uint8).reshape(1, 1, 3)
        return o3d.geometry.Image(texel), corners
    rgb = np.ascontiguousarray(np.flipud(np.asarray(image.convert('RGB'), dtype=np.uint8)))
    return o3d.geometry.Image(rgb), np.asarray(uv, float)[np.asarray(part.faces)].reshape(-1, 2)


def _vertex_colours(part) -> np.ndarray | None:
    """Per-vertex colours in [0, 1] when the part has them (OBJ ``v x y z r g b``), else None."""
    visual = part.visual
    if getattr(visual, 'kind', None) != 'vertex':
        return None
    colours = np.asarray(visual.vertex_colors)[:, :3]
    return colours.astype(float) / 255.0 if colours.dtype == np.uint8 else np.clip(colours.astype(float), 0, 1)


def _make_consistent(mesh: o3d.geometry.TriangleMesh) -> None:
    """Give the Assimp mesh's attributes one entry per vertex or triangle corner, or none."""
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
