"""A ground robot's part of the voxel map: the floor under each voxel, the space it moves in, its camera layer.

A voxel's floor is the nearest occupied voxel below it, its surface taken at that voxel's
centre; the robot's own floor is known exactly (``camera_height`` under its camera) and,
where the camera has not looked at that level yet, taken to go on. The robot moves in the
free voxels at most ``top`` over a floor it has seen and can walk to from its own; its
camera stands in the layer of those at ``camera_height`` (asr_common.ground_reach).
Between neighbouring columns the floor may change by ``max_climb`` plus one voxel, as the
floors are known to a voxel: two at 0.3 m, a stair's risers but not a desk's top (a bed's
edge is too close to tell; the bridge's exact check stops the robot there).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from asr_common.ground_reach import GroundReach
from asr_common.map_layout import VoxelState

NO_FLOOR = -(10**6)  # the level of a voxel with no floor seen under it: no move keeps its footing there


class Floors(NamedTuple):
    """Per voxel, the z index of the floor voxel under it (``NO_FLOOR``: none seen), and how far a move may climb."""

    levels: np.ndarray  # int (nx, ny, nz)
    climb: int  # voxels the floor may rise or fall between two neighbouring samples of a move
    occupied: np.ndarray | None = None  # bool (nx, ny, nz): what the base's sides must keep clear of
    body: int = 2  # voxels over a floor voxel where the base's sides are probed: a step's height plus its radius
    radius: float = 0.5  # voxels: the base's radius, a hair under so that a voxel centre's own voxel holds it

    def keeps_footing(self, cells: np.ndarray) -> bool:
        """Whether a move through these voxels, in order, never steps up or down more than ``climb``.

        Voxels with no floor seen under them are passed over: whether a move may cross them at
        all is the free-space check's to say (an edge kept as the only way, the bridge checks).
        """
        levels = self.levels[tuple(np.asarray(cells).T)]
        levels = levels[levels != NO_FLOOR]
        return bool(np.all(np.abs(np.diff(levels)) <= self.climb))

    def sides_clear(self, points: np.ndarray, direction: np.ndarray) -> bool:
        """Whether a move's base keeps its radius to either side at a step's height over its floor.

        The camera's line may be clear where the base is not: beside a flight the first treads
        are within the footing's reach, but those above a step's height meet the base's side.
        Ahead and behind are the footing's to judge.
        """
        flat = np.array([direction[0], direction[1], 0.0])
        if self.occupied is None or not len(points) or np.linalg.norm(flat) < 1e-9:
            return True
        side = np.array([-flat[1], flat[0], 0.0]) / np.linalg.norm(flat)
        levels = self.levels[tuple(np.round(points).astype(np.int64).T)]
        base = np.array(points, dtype=float)[levels != NO_FLOOR]
        base[:, 2] = levels[levels != NO_FLOOR] + self.body
        probes = np.floor(np.concatenate([base + self.radius * side, base - self.radius * side]) + 0.5)
        probes = probes.astype(np.int64)
        inside = np.all((probes >= 0) & (probes < np.array(self.occupied.shape)), axis=1)
        return not self.occupied[tuple(probes[inside].T)].any()


class GroundSpace(NamedTuple):
    """Where a ground robot goes on one map."""

    floors: Floors
    space: np.ndarray  # bool: free voxels from just above a seen floor up to ``top`` metres over it
    layer: np.ndarray  # bool: the voxels of ``space`` that hold the camera at its height
    floor_z: np.ndarray  # float, per voxel: world height of its floor's surface (NaN: none)


def floor_levels(states: np.ndarray) -> np.ndarray:
    """The z index of the nearest occupied voxel below each voxel (-1 where there is none)."""
    levels = np.full(states.shape, -1, np.int64)
    below = np.full(states.shape[:2], -1, np.int64)
    for z in range(states.shape[2]):
        levels[:, :, z] = below
        below = np.where(states[:, :, z] == VoxelState.OCCUPIED, z, below)
    return levels


def _with_robot_floor(states: np.ndarray, level: int) -> np.ndarray:
    """The states with the unknown voxels at the robot's floor level occupied: the floor it stands on goes on.

    At the start the camera has seen the floor only a few metres ahead (its lowest ray meets it
    there): without this, the robot could go nowhere near it. A hole seen as free stays a hole.
    """
    states = states.copy()
    if 0 <= level < states.shape[2]:
        plane = states[:, :, level]
        plane[plane == VoxelState.UNKNOWN] = VoxelState.OCCUPIED
    return states


def reachable_floors(space: np.ndarray, levels: np.ndarray, *, start: np.ndarray, climb: int) -> np.ndarray:
    """The voxels of ``space`` over a floor the robot can walk to from the floor cell ``start`` (x, y, level).

    Floor cells are (column, level) pairs; two of neighbouring columns join when their
    levels differ by at most ``climb``. A desk's top is a floor too, but not one joined to
    the robot's: the space over it is left out, or the graph's ways would run across it.
    """
    cells = np.argwhere(space)
    if not len(cells):
        return space
    keys = np.column_stack([cells[:, :2], levels[tuple(cells.T)]])
    floors, owner = np.unique(keys, axis=0, return_inverse=True)
    low = floors.min(0)
    index = -np.ones(floors.max(0) - low + 1, np.int64)
    index[tuple((floors - low).T)] = np.arange(len(floors))
    rows, cols = [], []
    for dx, dy, dl in ((dx, dy, dl) for dx in (-1, 0, 1) for dy in (-1, 0, 1) for dl in range(-climb, climb + 1)
                       if (dx, dy) != (0, 0)):
        other = floors - low + (dx, dy, dl)
        inside = np.all((other >= 0) & (other < np.array(index.shape)), axis=1)
        found = np.full(len(floors), -1, np.int64)
        found[inside] = index[tuple(other[inside].T)]
        rows.append(np.flatnonzero(found >= 0))
        cols.append(found[found >= 0])
    rows, cols = np.concatenate(rows), np.concatenate(cols)
    graph = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(len(floors),) * 2)
    _, label = connected_components(graph, directed=False)
    distance = np.abs(floors - start).sum(1)  # the robot's floor cell, or the nearest one seen
    reachable = label == label[int(np.argmin(distance))]
    result = np.zeros_like(space)
    result[tuple(cells[reachable[owner.reshape(-1)]].T)] = True
    return result


def ground_space(states: np.ndarray, *, origin: np.ndarray, resolution: float, robot: np.ndarray,
                 reach: GroundReach, top: float, radius: float = 0.15) -> GroundSpace:
    """The ground robot's space on a map whose camera stands at ``robot`` (its floor is ``camera_height`` below);
    ``radius``: its base's, in metres."""
    robot_floor = float(robot[2]) - reach.camera_height
    # The voxel that holds the floor's surface: the one below when the surface is its top face (a voxel boundary).
    floor_cell = np.floor((np.array([robot[0], robot[1], robot_floor]) - origin) / resolution - [0, 0, 1e-3])
    floor_cell = floor_cell.astype(np.int64)
    # The map's grid spans what was seen: the floor under the robot may lie below it (not looked at yet).
    pad = max(0, -int(floor_cell[2]))
    padded = np.concatenate([np.full((*states.shape[:2], pad), VoxelState.UNKNOWN, states.dtype), states], axis=2)
    levels = floor_levels(_with_robot_floor(padded, int(floor_cell[2]) + pad))[:, :, pad:]
    seen = levels >= 0
    levels = np.where(seen, levels - pad, NO_FLOOR)
    z = np.arange(states.shape[2])[None, None, :]
    height = np.where(seen, (z - levels) * resolution, np.inf)  # voxel centre over the floor voxel's centre
    # a stair whose run is shorter than a voxel shows two risers in one column
    climb = int(np.floor(reach.max_climb / resolution + 1e-9)) + 1
    space = reachable_floors((states == VoxelState.FREE) & seen & (height <= top), levels, climb=climb,
                             start=floor_cell)
    floor_z = np.where(seen, origin[2] + (levels + 0.5) * resolution, np.nan)
    floor_z[_own_floor(levels, floor_cell=int(floor_cell[2]), floor_z=robot_floor, origin_z=float(origin[2]),
                       resolution=resolution)] = robot_floor
    camera_index = np.floor((floor_z + reach.camera_height - origin[2]) / resolution)
    layer = space & (camera_index == z) & ~beside_a_drop(floor_z, drop=reach.max_climb + resolution)
    body = max(1, int(round((reach.max_climb + radius) / resolution)))
    floors = Floors(levels, climb, states == VoxelState.OCCUPIED, body, max(radius / resolution - 1e-6, 0.0))
    return GroundSpace(floors, space, layer, floor_z)


def beside_a_drop(floor_z: np.ndarray, *, drop: float) -> np.ndarray:
    """The voxels with a neighbouring column (of eight) whose floor, at the same height, lies more than ``drop``
    metres lower: the edge of a landing over a stairwell, a table's top. A view there would have the base
    stand at the edge, or in a column that holds both the edge and the void beside it, where the floor under
    the view's exact place is the one far below."""
    padded = np.pad(floor_z, ((1, 1), (1, 1), (0, 0)), constant_values=np.nan)
    lowest = np.full(floor_z.shape, np.inf)
    nx, ny = floor_z.shape[:2]
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            if dx or dy:
                neighbour = padded[1 + dx:1 + dx + nx, 1 + dy:1 + dy + ny]
                lowest = np.fmin(lowest, np.where(np.isnan(neighbour), np.inf, neighbour))
    return floor_z - lowest > drop


def _own_floor(levels: np.ndarray, *, floor_cell: int, floor_z: float, origin_z: float,
               resolution: float) -> np.ndarray:
    """The voxels whose floor is the robot's own, whose height is known exactly.

    A level floor lies on a voxel boundary (the grid starts at whole voxels from the first
    camera's floor), and its points fall on either side of it: where only the voxel above the
    boundary was seen occupied, that voxel's centre would put the floor half a voxel too high,
    and a view there half a voxel above where the mount holds the camera. So the voxel above
    counts as the robot's floor too; a step lower than a voxel up from it is taken for it.
    """
    own = levels == floor_cell
    offset = (floor_z - origin_z) / resolution
    if abs(offset - round(offset)) < 0.05:  # within 5 % of a voxel of a boundary
        own |= levels == floor_cell + 1
    return own


def at_camera_height(points: np.ndarray, ground: GroundSpace, *, origin: np.ndarray, resolution: float,
                     reach: GroundReach) -> np.ndarray:
    """Points of the camera layer moved to ``camera_height`` above their floor."""
    points = np.array(points, dtype=float).reshape(-1, 3)
    cells = np.floor((points - origin) / resolution).astype(np.int64)
    points[:, 2] = ground.floor_z[tuple(cells.T)] + reach.camera_height
    return points
