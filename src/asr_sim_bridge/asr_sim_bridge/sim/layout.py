"""Procedural apartments as boxes: rooms on a grid joined by doors, furniture, clutter, stairs.

Deterministic by seed. The layout is kept as boxes (obstacles and free regions) so
that free space is exact; ``builtin_scenes`` turns it into a mesh.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from asr_sim_bridge.sim.geometry import Box

WALL = 0.12
SLAB = 0.15
HEIGHT = 2.6
DOOR_WIDTH = 0.9
DOOR_HEIGHT = 2.05
STEP_RISE = 0.196
STEP_RUN = 0.26
STAIR_WIDTH = 1.0


class Solid(NamedTuple):
    """An obstacle box and the kind of surface it is (selects its material family)."""

    box: Box
    kind: str  # 'floor', 'ceiling', 'wall', 'furniture', 'clutter', 'stairs'


class Layout(NamedTuple):
    """Boxes of a scene: solids, free regions (rooms, doors, stairwell) and the start position."""

    solids: list[Solid]
    rooms: list[Box]
    openings: list[Box]  # door and stairwell openings: free, join rooms
    start: np.ndarray


def _box(low, high) -> Box:
    return Box(np.asarray(low, dtype=float), np.asarray(high, dtype=float))


def _spanning_doors(rng: np.random.Generator, cols: int, rows: int) -> set[tuple[tuple[int, int], tuple[int, int]]]:
    """Doors of a random spanning tree over the room grid plus, sometimes, one loop."""
    cells = [(i, j) for i in range(cols) for j in range(rows)]
    edges = [((i, j), (i + 1, j)) for i in range(cols - 1) for j in range(rows)]
    edges += [((i, j), (i, j + 1)) for i in range(cols) for j in range(rows - 1)]
    order = rng.permutation(len(edges))
    parent = {c: c for c in cells}

    def find(c):
        while parent[c] != c:
            c = parent[c]
        return c

    doors, spare = set(), []
    for k in order:
        a, b = edges[k]
        if find(a) != find(b):
            parent[find(a)] = find(b)
            doors.add(edges[k])
        else:
            spare.append(edges[k])
    if spare and rng.random() < 0.5:
        doors.add(spare[0])
    return doors


def _wall_with_door(axis: int, at: float, span: tuple[float, float], z0: float, door: tuple[float, float] | None):
    """Wall pieces of a wall normal to ``axis`` at coordinate ``at``, with an optional door gap."""
    def piece(s0: float, s1: float, h0: float, h1: float) -> Box:
        low, high = [0.0, 0.0, h0], [0.0, 0.0, h1]
        low[axis], high[axis] = at - WALL / 2, at + WALL / 2
        low[1 - axis], high[1 - axis] = s0, s1
        return _box(low, high)

    top = z0 + HEIGHT
    if door is None:
        return [piece(span[0], span[1], z0, top)], None
    d0, d1 = door
    walls = [piece(span[0], d0, z0, top), piece(d1, span[1], z0, top), piece(d0, d1, z0 + DOOR_HEIGHT, top)]
    return walls, piece(d0, d1, z0, z0 + DOOR_HEIGHT)


def storey(rng: np.random.Generator, xs: np.ndarray, ys: np.ndarray,
           z0: float) -> tuple[list[Solid], list[Box], list[Box]]:
    """Walls, rooms and doors of one storey whose room grid lines are ``xs`` by ``ys``."""
    cols, rows = len(xs) - 1, len(ys) - 1
    solids, rooms, doors = [], [], []
    for i in range(cols):
        for j in range(rows):
            rooms.append(_box([xs[i] + WALL / 2, ys[j] + WALL / 2, z0],
                              [xs[i + 1] - WALL / 2, ys[j + 1] - WALL / 2, z0 + HEIGHT]))
    connected = _spanning_doors(rng, cols, rows)
    for i in range(cols + 1):  # walls normal to x
        for j in range(rows):
            gap = None
            if 0 < i < cols and ((i - 1, j), (i, j)) in connected:
                c = rng.uniform(ys[j] + 0.6 + DOOR_WIDTH / 2, ys[j + 1] - 0.6 - DOOR_WIDTH / 2)
                gap = (c - DOOR_WIDTH / 2, c + DOOR_WIDTH / 2)
            pieces, door = _wall_with_door(0, xs[i], (ys[j] - WALL / 2, ys[j + 1] + WALL / 2), z0, gap)
            solids += [Solid(p, 'wall') for p in pieces]
            doors += [door] if door is not None else []
    for j in range(rows + 1):  # walls normal to y
        for i in range(cols):
            gap = None
            if 0 < j < rows and ((i, j - 1), (i, j)) in connected:
                c = rng.uniform(xs[i] + 0.6 + DOOR_WIDTH / 2, xs[i + 1] - 0.6 - DOOR_WIDTH / 2)
                gap = (c - DOOR_WIDTH / 2, c + DOOR_WIDTH / 2)
            pieces, door = _wall_with_door(1, ys[j], (xs[i] - WALL / 2, xs[i + 1] + WALL / 2), z0, gap)
            solids += [Solid(p, 'wall') for p in pieces]
            doors += [door] if door is not None else []
    return solids, rooms, doors


def _keepout(room: Box, doors: list[Box]) -> list[Box]:
    """Regions of a room that furniture must leave free: before each door and the centre."""
    keep = [_box(d.low - [0.9, 0.9, 0.0], d.high + [0.9, 0.9, 0.0]) for d in doors]
    c = room.centre
    keep.append(_box([c[0] - 0.6, c[1] - 0.6, room.low[2]], [c[0] + 0.6, c[1] + 0.6, room.high[2]]))
    return keep


def _overlaps(a: Box, b: Box) -> bool:
    return bool(np.all(a.low < b.high) and np.all(b.low < a.high))


def furnish(rng: np.random.Generator, room: Box, doors: list[Box], blocked: list[Box]) -> list[Solid]:
    """One to three pieces of furniture along the walls and some clutter on them and the floor."""
    keep = _keepout(room, doors) + blocked
    solids: list[Solid] = []
    tops: list[Box] = []
    z = room.low[2]
    for _ in range(int(rng.integers(1, 4))):
        for _attempt in range(20):
            w, d = rng.uniform(0.6, 1.8), rng.uniform(0.4, 0.9)
            h = rng.choice([0.45, 0.75, 1.1, 1.8])
            if rng.random() < 0.5:
                w, d = d, w
            x = rng.choice([room.low[0] + 0.02, room.high[0] - w - 0.02, rng.uniform(room.low[0], room.high[0] - w)])
            y = (rng.choice([room.low[1] + 0.02, room.high[1] - d - 0.02]) if rng.random() < 0.7
                 else rng.uniform(room.low[1], room.high[1] - d))
            box = _box([x, y, z], [x + w, y + d, z + h])
            if np.any(box.low[:2] < room.low[:2]) or np.any(box.high[:2] > room.high[:2]):
                continue
            if any(_overlaps(box, k) for k in keep):
                continue
            solids.append(Solid(box, 'furniture'))
            keep.append(_box(box.low - [0.05, 0.05, 0], box.high + [0.05, 0.05, 0]))
            tops.append(box)
            break
    for top in tops:
        for _ in range(int(rng.integers(0, 4))):
            s = rng.uniform(0.08, 0.3, size=3)
            x = rng.uniform(top.low[0], max(top.low[0], top.high[0] - s[0]))
            y = rng.uniform(top.low[1], max(top.low[1], top.high[1] - s[1]))
            solids.append(Solid(_box([x, y, top.high[2]], [x + s[0], y + s[1], top.high[2] + s[2]]), 'clutter'))
    return solids


def stairs(x0: float, y0: float, z0: float, *, rise_total: float) -> tuple[list[Solid], Box]:
    """A straight flight along +x from (x0, y0) and the slab opening above it."""
    steps = int(np.ceil(rise_total / STEP_RISE))
    rise = rise_total / steps
    solids = [
        Solid(_box([x0 + k * STEP_RUN, y0, z0],
                   [x0 + (k + 1) * STEP_RUN, y0 + STAIR_WIDTH, z0 + (k + 1) * rise]), 'stairs')
        for k in range(steps)
    ]
    length = steps * STEP_RUN
    # The top step is flush with the upper floor, so the opening ends where the flight does.
    opening = _box([x0 - 0.1, y0, z0 + HEIGHT], [x0 + length, y0 + STAIR_WIDTH, z0 + HEIGHT + SLAB])
    return solids, opening


def slab_with_hole(low: np.ndarray, high: np.ndarray, hole: Box | None, kind: str) -> list[Solid]:
    """A horizontal slab, split into four pieces around a rectangular hole."""
    if hole is None:
        return [Solid(_box(low, high), kind)]
    (x0, y0), (x1, y1) = hole.low[:2], hole.high[:2]
    z = (low[2], high[2])
    parts = [
        _box([low[0], low[1], z[0]], [x0, high[1], z[1]]),
        _box([x1, low[1], z[0]], [high[0], high[1], z[1]]),
        _box([x0, low[1], z[0]], [x1, y0, z[1]]),
        _box([x0, y1, z[0]], [x1, high[1], z[1]]),
    ]
    return [Solid(p, kind) for p in parts if np.all(p.high - p.low > 1e-6)]
