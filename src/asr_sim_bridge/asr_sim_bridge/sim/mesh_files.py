"""Scenes from users' mesh files: Replica PLY, Habitat GLB/GLTF, Gibson/MP3D OBJ, exports and scans.

A file is read and repaired by ``mesh_reading``, turned so its up axis is world +z,
coloured by ``mesh_colours`` and given estimated free space by ``free_space_estimate``;
``Scene.notes`` says what was repaired or changed, for the caller to log.
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np

from asr_common.errors import SceneError
from asr_common.geometry import camera_pose
from asr_sim_bridge.sim.free_space_estimate import estimate_free_space
from asr_sim_bridge.sim.geometry import Box
from asr_sim_bridge.sim.mesh_colours import ConstantColour, TexturedMaterials, VertexColours, surface_colour
from asr_sim_bridge.sim.mesh_reading import SUPPORTED_SUFFIXES, MeshRepairs, read_mesh
from asr_sim_bridge.sim.scene import Scene

__all__ = ['SUPPORTED_SUFFIXES', 'ConstantColour', 'MeshOptions', 'MeshRepairs', 'TexturedMaterials',
           'VertexColours', 'load_mesh_scene', 'mesh_options', 'read_mesh', 'surface_colour', 'up_rotation']

# Rotations taking the named axis of the file to world +z (all proper, det = +1).
_UP_ROTATIONS = {
    'z': np.eye(3),
    '-z': np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]),
    'y': np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]),
    '-y': np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]]),
    'x': np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]),
    '-x': np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]),
}


class MeshOptions(NamedTuple):
    """How a mesh file becomes a scene; positions are in the scene's frame, after the up-axis turn."""

    up_axis: str = 'z'
    free_space_resolution: float = 0.1  # metres; coarsened when the grid would pass MAX_VOXELS
    start_position: tuple[float, float, float] | None = None  # None: on the ground near the centre
    bounds: tuple[float, ...] | None = None  # (x0, y0, z0, x1, y1, z1): explore only this box
    start_height: float = 1.2  # metres above the ground of the default start


def mesh_options(*, up_axis: str = 'z', free_space_resolution: float = 0.1, start_position=(), bounds=(),
                 start_height: float = 1.2) -> MeshOptions:
    """MeshOptions from parameter values, where an empty list means 'not given'; SceneError when malformed."""
    start = _numbers('start_position', start_position, count=3, form='x y z')
    box = _numbers('bounds', bounds, count=6, form='x0 y0 z0 x1 y1 z1')
    if box and not np.all(np.array(box[3:]) > box[:3]):
        raise SceneError(f'bounds must be x0 y0 z0 x1 y1 z1 with x1 > x0, y1 > y0 and z1 > z0, not {list(box)!r}.')
    if not (isinstance(free_space_resolution, (int, float)) and np.isfinite(free_space_resolution)
            and free_space_resolution > 0):
        raise SceneError(f'free_space_resolution must be a positive number of metres, not {free_space_resolution!r}.')
    up_rotation(up_axis)
    return MeshOptions(up_axis=up_axis, free_space_resolution=float(free_space_resolution),
                       start_position=start or None, bounds=box or None, start_height=float(start_height))


def _numbers(name: str, values, *, count: int, form: str) -> tuple[float, ...]:
    """``count`` finite numbers from a parameter value, or () when it is empty or None."""
    try:
        numbers = tuple(float(v) for v in (values if values is not None else ()))
    except (TypeError, ValueError):
        numbers = (float('nan'),)
    if numbers and (len(numbers) != count or not np.isfinite(numbers).all()):
        raise SceneError(f'{name} must be {count} finite numbers ({form}) or empty, not {values!r}.')
    return numbers


def up_rotation(up_axis: str) -> np.ndarray:
    """The rotation (3, 3) that turns the file's ``up_axis`` into world +z."""
    try:
        return _UP_ROTATIONS[up_axis].copy()
    except (KeyError, TypeError):
        raise SceneError(
            f"up_axis {up_axis!r} is not one of {', '.join(repr(a) for a in _UP_ROTATIONS)}.") from None


def load_mesh_scene(path: str | Path, *, options: MeshOptions = MeshOptions(), up_axis: str | None = None,
                    start_position=None, free_space_resolution: float | None = None) -> Scene:
    """A scene from a mesh file, turned so ``up_axis`` is world +z, with estimated free space.

    The keyword shorthands override ``options``. Without a start position the episode
    starts ``start_height`` above the ground near the centre of the explored region.
    """
    overrides = {'up_axis': up_axis, 'start_position': start_position, 'free_space_resolution': free_space_resolution}
    options = options._replace(**{key: value for key, value in overrides.items() if value is not None})
    path = Path(path)
    rotation = up_rotation(options.up_axis)
    mesh, repairs = read_mesh(path)
    if options.up_axis != 'z':
        mesh.rotate(rotation, center=np.zeros(3))
    bounds = Box(np.array(options.bounds[:3]), np.array(options.bounds[3:])) if options.bounds else None
    estimate = estimate_free_space(mesh, resolution=options.free_space_resolution,
                                   start_position=options.start_position, bounds=bounds,
                                   start_height=options.start_height, name=str(path))
    return Scene(name=path.stem, seed=None, mesh=mesh, colour=surface_colour(mesh), free_space=estimate.free_space,
                 start_pose=camera_pose(estimate.start, yaw=0.0), rooms=(), doors=(), region=bounds,
                 notes=(repairs.describe(str(path)), *estimate.notes))
