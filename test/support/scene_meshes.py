"""Mesh files as third parties ship them: OBJ quads and n-gons, line faces, zero-area and duplicate geometry,
a missing texture, y up, and a building site of open courtyards (no ceiling) over 100 m across."""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np


class Quad(NamedTuple):
    """Four corners, counter-clockwise seen from the side the normal points to."""

    corners: np.ndarray  # (4, 3)


def box_quads(low: tuple[float, ...], high: tuple[float, ...]) -> list[Quad]:
    """The six faces of an axis-aligned box, normals pointing in (seen from inside)."""
    (x0, y0, z0), (x1, y1, z1) = low, high
    faces = [
        [(x0, y0, z0), (x1, y0, z0), (x1, y1, z0), (x0, y1, z0)],  # floor
        [(x0, y0, z1), (x0, y1, z1), (x1, y1, z1), (x1, y0, z1)],  # ceiling
        [(x0, y0, z0), (x0, y0, z1), (x1, y0, z1), (x1, y0, z0)],
        [(x0, y1, z0), (x1, y1, z0), (x1, y1, z1), (x0, y1, z1)],
        [(x0, y0, z0), (x0, y1, z0), (x0, y1, z1), (x0, y0, z1)],
        [(x1, y0, z0), (x1, y0, z1), (x1, y1, z1), (x1, y1, z0)],
    ]
    return [Quad(np.array(face, dtype=float)) for face in faces]


def wall_with_door(start: tuple[float, float], end: tuple[float, float], *, height: float,
                   door: float = 1.0, door_height: float = 2.1) -> list[Quad]:
    """A vertical wall from ``start`` to ``end`` on the ground with a door opening in its middle."""
    a, b = np.array(start, dtype=float), np.array(end, dtype=float)
    length = float(np.linalg.norm(b - a))
    along = (b - a) / length
    left, right = (length - door) / 2, (length + door) / 2

    def quad(s0: float, s1: float, z0: float, z1: float) -> Quad:
        p0, p1 = a + s0 * along, a + s1 * along
        return Quad(np.array([[*p0, z0], [*p1, z0], [*p1, z1], [*p0, z1]]))

    return [quad(0.0, left, 0.0, height), quad(right, length, 0.0, height), quad(left, right, door_height, height)]


def building(x: float, y: float, *, size: float, height: float) -> list[Quad]:
    """A hollow building: four walls with a door each, a roof and a storey floor."""
    x1, y1 = x + size, y + size
    quads = wall_with_door((x, y), (x1, y), height=height) + wall_with_door((x1, y), (x1, y1), height=height)
    quads += wall_with_door((x1, y1), (x, y1), height=height) + wall_with_door((x, y1), (x, y), height=height)
    roof = Quad(np.array([[x, y, height], [x, y1, height], [x1, y1, height], [x1, y, height]]))
    return quads + [roof]


def building_site(*, extent: float = 150.0, blocks: int = 5, height: float = 30.0) -> list[Quad]:
    """A square site ``extent`` metres across: a ground plane and ``blocks`` x ``blocks`` buildings
    up to ``height`` m tall with courtyards between them, open to the sky."""
    ground = Quad(np.array([[0, 0, 0], [extent, 0, 0], [extent, extent, 0], [0, extent, 0]], dtype=float))
    pitch = extent / blocks
    quads = [ground]
    rng = np.random.default_rng(0)
    for i in range(blocks):
        for j in range(blocks):
            tall = height if (i + j) % 3 == 0 else float(rng.uniform(4.0, height / 2))
            quads += building(i * pitch + 0.2 * pitch, j * pitch + 0.2 * pitch, size=0.6 * pitch, height=tall)
    return quads


def to_y_up(points: np.ndarray) -> np.ndarray:
    """World z-up points as a y-up file stores them (the inverse of the loader's y-up turn)."""
    return np.column_stack([points[:, 0], points[:, 2], -points[:, 1]])


def write_obj(path: Path, quads: list[Quad], *, y_up: bool = False, extra_lines: tuple[str, ...] = ()) -> Path:
    """An OBJ of one quad face per ``Quad`` (four vertices each, none shared), plus raw ``extra_lines``."""
    corners = np.concatenate([quad.corners for quad in quads]) if quads else np.zeros((0, 3))
    if y_up:
        corners = to_y_up(corners)
    lines = [f'v {x:.6f} {y:.6f} {z:.6f}' for x, y, z in corners]
    lines += [f'f {4 * k + 1} {4 * k + 2} {4 * k + 3} {4 * k + 4}' for k in range(len(quads))]
    path.write_text('\n'.join(lines + list(extra_lines)) + '\n')
    return path
