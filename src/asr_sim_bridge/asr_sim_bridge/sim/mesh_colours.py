"""Surface colour of mesh-file scenes at ray hits: textures per material, vertex colours, or one grey.

Open3D conventions the providers rely on (checked by the tests): textures are stored
bottom row first and uvs are OpenGL's (v up), so texel row = v * height; ``numpy.asarray``
of an empty ``o3d.geometry.Image`` aborts the process, so every texture is checked with
``is_empty()`` first.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import open3d as o3d

from asr_sim_bridge.sim.scene import SurfaceColour

DEFAULT_GREY = (0.5, 0.5, 0.5)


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
