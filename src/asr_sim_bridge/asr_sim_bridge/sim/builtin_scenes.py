"""Built-in scenes: procedural apartments, deterministic by name and seed.

``two_room`` (two rooms and a door), ``apartment`` (four to six rooms) and
``two_storey`` (two floors of four rooms joined by a stairwell). Each family's seeds fall in
three groups: training scenes (below VALIDATION_SEED_BASE), validation scenes (for choosing
parameters, training lengths and checkpoints) and, from TEST_SEED_BASE on, the test scenes
Table I reports, which nothing is tuned on. With ASR_HOLD_OUT_TEST_SCENES set (the test
suite and the tuning benchmarks set it) a test scene is refused, so that no test or tuning
run can use one.
"""

from __future__ import annotations

import os
from enum import Enum

import numpy as np
import open3d as o3d

from asr_common.errors import SceneError
from asr_common.geometry import camera_pose
from asr_sim_bridge.sim import layout as lay
from asr_sim_bridge.sim.geometry import Box
from asr_sim_bridge.sim.materials import Pattern, ProceduralMaterials, random_material
from asr_sim_bridge.sim.scene import FreeSpace, Scene

BUILTIN_SCENES = ('two_room', 'apartment', 'two_storey')
VALIDATION_SEED_BASE = 1_000_000
TEST_SEED_BASE = 2_000_000
HOLD_OUT_VARIABLE = 'ASR_HOLD_OUT_TEST_SCENES'
FREE_SPACE_RESOLUTION = 0.1
CAMERA_HEIGHT = 1.2
# metres of floor between the wall and the flight's first step: where a ground robot turns onto it
# (with 0.3 m it had to thread a 0.2 m gap, which a planner on 0.3 m voxels never found)
LANDING = 0.75
STOREY = lay.HEIGHT + lay.SLAB  # floor to floor: the height of two_storey's upper floor
PALETTE = 4  # materials per kind of surface
_KIND_PATTERNS = {'floor': Pattern.NOISE, 'ceiling': Pattern.NOISE, 'stairs': Pattern.STRIPES}


class SeedFamily(Enum):
    """Which scenes a seed belongs to: training, validation or held-out test scenes."""

    TRAIN = 'train'
    VALIDATION = 'validation'
    TEST = 'test'


_FAMILY_BASE = {SeedFamily.TRAIN: 0, SeedFamily.VALIDATION: VALIDATION_SEED_BASE, SeedFamily.TEST: TEST_SEED_BASE}


def seed_for(family: SeedFamily, index: int) -> int:
    """The seed of the ``index``-th scene of a family."""
    if not 0 <= index < VALIDATION_SEED_BASE:
        raise ValueError(f'a scene index lies in [0, {VALIDATION_SEED_BASE}), not {index}')
    return _FAMILY_BASE[family] + index


def family_of(seed: int) -> SeedFamily:
    if seed >= TEST_SEED_BASE:
        return SeedFamily.TEST
    return SeedFamily.VALIDATION if seed >= VALIDATION_SEED_BASE else SeedFamily.TRAIN


def holding_out_test_scenes() -> bool:
    """Whether this process refuses test scenes (ASR_HOLD_OUT_TEST_SCENES set and not 0)."""
    return os.environ.get(HOLD_OUT_VARIABLE, '') not in ('', '0')


def _grid(rng: np.random.Generator, count: int, low: float, high: float) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(rng.uniform(low, high, size=count))])


def make_layout(name: str, seed: int) -> lay.Layout:
    """The boxes of built-in scene ``name`` for ``seed``."""
    if name not in BUILTIN_SCENES:
        raise SceneError(f"Unknown built-in scene '{name}'; choose one of {', '.join(BUILTIN_SCENES)} or a mesh file.")
    if family_of(seed) is SeedFamily.TEST and holding_out_test_scenes():
        raise SceneError(f'Seed {seed} is one of the test scenes Table I reports, held out while {HOLD_OUT_VARIABLE} '
                         f'is set; tests and tuning use training or validation seeds (below {TEST_SEED_BASE}).')
    rng = np.random.default_rng([BUILTIN_SCENES.index(name), seed])
    storeys = 2 if name == 'two_storey' else 1
    cols, rows = {'two_room': (2, 1), 'apartment': (int(rng.integers(2, 4)), 2), 'two_storey': (2, 2)}[name]
    xs = _grid(rng, cols, 5.0 if storeys == 2 else 3.0, 5.5 if storeys == 2 else 5.0)  # landing and flight: 4.8 m
    ys = _grid(rng, rows, 3.0, 4.5)
    pitch = STOREY
    low = np.array([xs[0] - lay.WALL, ys[0] - lay.WALL])
    high = np.array([xs[-1] + lay.WALL, ys[-1] + lay.WALL])
    solids = [lay.Solid(lay._box([*low, -lay.SLAB], [*high, 0.0]), 'floor')]
    rooms, openings, per_storey = [], [], []
    stair_solids, hole = [], None
    if storeys == 2:
        stair_solids, hole = lay.stairs(xs[0] + lay.WALL + LANDING, ys[0] + lay.WALL / 2 + 0.02, 0.0,
                                        rise_total=pitch)
        openings.append(hole)
    for level in range(storeys):
        z0 = level * pitch
        walls, level_rooms, doors = lay.storey(rng, xs, ys, z0)
        solids += walls
        rooms += level_rooms
        openings += doors
        per_storey.append((level_rooms, doors))
        top_hole = hole if level == 0 else None
        solids += lay.slab_with_hole(np.array([*low, z0 + lay.HEIGHT]), np.array([*high, z0 + pitch]), top_hole,
                                     'ceiling' if level == storeys - 1 else 'floor')
    solids += stair_solids
    for level, (level_rooms, doors) in enumerate(per_storey):
        blocked = []
        if hole is not None:  # stairs, their landings, and the opening above them stay clear
            blocked.append(lay._box(hole.low - [0.9, 0.3, pitch + 1], hole.high + [0.9, 0.3, pitch + 1]))
        for room in level_rooms:
            solids += lay.furnish(rng, room, doors, blocked)
    start_room = rooms[len(rooms) // storeys - 1]
    start = np.array([*start_room.centre[:2], start_room.low[2] + CAMERA_HEIGHT])
    return lay.Layout(solids, rooms, openings, start)


_BOX_FACE_AXES = np.array([2, 2, 2, 2, 1, 1, 0, 0, 1, 1, 0, 0])  # normal axis of each triangle of _box_mesh


def _box_mesh(boxes: list[Box]) -> tuple[np.ndarray, np.ndarray]:
    corners = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]], float)
    faces = np.array([[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4],
                      [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]])
    lows = np.array([b.low for b in boxes])
    sizes = np.array([b.high - b.low for b in boxes])
    vertices = (lows[:, None, :] + corners[None] * sizes[:, None, :]).reshape(-1, 3)
    triangles = (faces[None] + 8 * np.arange(len(boxes))[:, None, None]).reshape(-1, 3)
    return vertices, triangles


def exact_free_space(layout: lay.Layout, *, resolution: float) -> FreeSpace:
    """Voxels whose centre lies in a room or opening and that touch no solid."""
    boxes = [s.box for s in layout.solids]
    low = np.min([b.low for b in boxes], axis=0)
    high = np.max([b.high for b in boxes], axis=0)
    shape = np.ceil((high - low) / resolution).astype(int)
    centres = low + (np.indices(shape).reshape(3, -1).T + 0.5) * resolution
    free = np.zeros(len(centres), dtype=bool)
    for region in layout.rooms + layout.openings:
        free |= region.contains(centres)
    free = free.reshape(shape)
    for box in boxes:
        i0 = np.clip(np.floor((box.low - low) / resolution + 1e-9).astype(int), 0, shape)
        i1 = np.clip(np.ceil((box.high - low) / resolution - 1e-9).astype(int), 0, shape)
        free[i0[0]:i1[0], i0[1]:i1[1], i0[2]:i1[2]] = False
    return FreeSpace(low, resolution, free, exact=True)


def builtin_scene(name: str, seed: int = 0) -> Scene:
    """Built-in scene ``name`` for ``seed``: mesh, textures, exact free space, start pose."""
    layout = make_layout(name, seed)
    vertices, triangles = _box_mesh([s.box for s in layout.solids])
    mesh = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(vertices), o3d.utility.Vector3iVector(triangles))
    rng = np.random.default_rng([BUILTIN_SCENES.index(name), seed, 1])
    palette = {kind: [random_material(rng, pattern=_KIND_PATTERNS.get(kind)) for _ in range(PALETTE)]
               for kind in ('floor', 'ceiling', 'wall', 'furniture', 'clutter', 'stairs')}
    kinds = list(palette)
    materials = [m for kind in kinds for m in palette[kind]]
    choice = [kinds.index(s.kind) * PALETTE + int(rng.integers(0, PALETTE)) for s in layout.solids]
    axes = np.tile(_BOX_FACE_AXES, len(layout.solids))
    colour = ProceduralMaterials(np.repeat(np.array(choice), 12), axes, materials)
    return Scene(
        name=name, seed=seed, mesh=mesh, colour=colour,
        free_space=exact_free_space(layout, resolution=FREE_SPACE_RESOLUTION),
        start_pose=camera_pose(layout.start, yaw=0.0),
        rooms=tuple(layout.rooms), doors=tuple(layout.openings),
    )
