"""Procedural surface textures: high-frequency patterns so that photometric metrics mean something.

Colour is a function of the hit point in the plane of the surface (a solid texture),
so built-in scenes need no UV maps: checkers, stripes, value noise and "prints",
all with a fine grain on top.
"""

from __future__ import annotations

from enum import IntEnum
from typing import NamedTuple

import numpy as np


class Pattern(IntEnum):
    """Texture kinds of the built-in scenes."""

    CHECKER = 0
    STRIPES = 1
    NOISE = 2
    PRINT = 3


class Material(NamedTuple):
    """Two colours mixed by a pattern at a spatial scale (metres)."""

    pattern: Pattern
    colour_a: tuple[float, float, float]
    colour_b: tuple[float, float, float]
    scale: float


TILE_METRES = 1.024
TILE_TEXELS = 256  # 4 mm texels


def random_material(rng: np.random.Generator, *, pattern: Pattern | None = None) -> Material:
    """A material with distinct colours and a scale between 3 and 26 cm that tiles the texture."""
    base = rng.uniform(0.15, 0.85, size=3)
    other = np.clip(base + rng.choice([-1, 1], size=3) * rng.uniform(0.15, 0.4, size=3), 0.05, 0.95)
    kind = Pattern(int(rng.integers(0, len(Pattern)))) if pattern is None else pattern
    return Material(kind, tuple(base), tuple(other), TILE_METRES / int(rng.integers(4, 33)))


def _hash01(i: np.ndarray, j: np.ndarray, salt: int) -> np.ndarray:
    h = (i * 73856093) ^ (j * 19349663) ^ (salt * 83492791)
    h = (h ^ (h >> 13)) * 1274126177
    return ((h ^ (h >> 16)) & 0xFFFFFF).astype(np.float64) / float(0x1000000)


def _value_noise(u: np.ndarray, v: np.ndarray, period: int, salt: int) -> np.ndarray:
    """Smooth noise with lattice spacing 1 that repeats every ``period`` cells."""
    i, j = np.floor(u).astype(np.int64), np.floor(v).astype(np.int64)
    fu, fv = u - i, v - j
    fu, fv = fu * fu * (3 - 2 * fu), fv * fv * (3 - 2 * fv)
    i0, j0, i1, j1 = i % period, j % period, (i + 1) % period, (j + 1) % period
    n00, n10, n01, n11 = (_hash01(a, b, salt) for a, b in ((i0, j0), (i1, j0), (i0, j1), (i1, j1)))
    return (n00 * (1 - fu) + n10 * fu) * (1 - fv) + (n01 * (1 - fu) + n11 * fu) * fv


def texture_tile(material: Material, *, salt: int) -> np.ndarray:
    """A seamless TILE_TEXELS-square uint8 RGB tile covering TILE_METRES of surface."""
    cells = TILE_METRES / material.scale  # an integer by construction
    period = int(round(cells))
    t = (np.arange(TILE_TEXELS) + 0.5) / TILE_TEXELS * period
    a, b = np.meshgrid(t, t)
    if material.pattern == Pattern.CHECKER:
        w = ((np.floor(a) + np.floor(b)) % 2).astype(float)
    elif material.pattern == Pattern.STRIPES:
        w = (np.floor(a + b) % 2).astype(float)
    elif material.pattern == Pattern.NOISE:
        w = 0.65 * _value_noise(a, b, period, salt) + 0.35 * _value_noise(4 * a, 4 * b, 4 * period, salt + 1)
    else:
        w = (np.sin(2 * np.pi * a / period * 3) *
             np.sin(2 * np.pi * b / period * 2 + np.sin(2 * np.pi * a / period)) > 0.1)
        w = w.astype(float)
    colour = np.asarray(material.colour_a) * (1 - w[..., None]) + np.asarray(material.colour_b) * w[..., None]
    grid = np.arange(TILE_TEXELS)
    grain = _hash01(grid[None, :], grid[:, None], salt + 7)
    return np.round(255 * np.clip(colour + 0.12 * (grain[..., None] - 0.5), 0, 1)).astype(np.uint8)


class ProceduralMaterials:
    """Surface colour (uint8) of a mesh whose triangles each carry a material index: tiled texture lookup."""

    def __init__(self, triangle_material: np.ndarray, triangle_axis: np.ndarray, materials: list[Material]) -> None:
        self._triangle_material = np.asarray(triangle_material, dtype=np.int32)
        self._triangle_axis = np.asarray(triangle_axis, dtype=np.int8)  # dominant normal axis per triangle
        self.tiles = np.stack([texture_tile(m, salt=k) for k, m in enumerate(materials)])
        self._texels = self.tiles.reshape(-1, 3)  # flat (material, row, column) for one np.take

    def __call__(self, triangles: np.ndarray, uvs: np.ndarray, points: np.ndarray, normals: np.ndarray) -> np.ndarray:
        material = self._triangle_material[triangles]
        axis = self._triangle_axis[triangles]
        scale = np.float32(TILE_TEXELS / TILE_METRES)
        u = np.where(axis == 0, points[:, 1], points[:, 0]) * scale
        v = np.where(axis == 2, points[:, 1], points[:, 2]) * scale
        # Texel indices wrap with a mask (TILE_TEXELS is a power of two), also for negative coordinates.
        iu = np.floor(u).astype(np.int32) & (TILE_TEXELS - 1)
        iv = np.floor(v).astype(np.int32) & (TILE_TEXELS - 1)
        flat = (material * TILE_TEXELS + iv) * TILE_TEXELS + iu
        return np.take(self._texels, flat, axis=0)
