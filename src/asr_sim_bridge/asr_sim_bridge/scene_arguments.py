"""The ``--scene`` options every command shares: a built-in scene or a mesh file, and how a mesh becomes a scene.

Given, they override the bridge's parameters (``sim_bridge:up_axis``, ``free_space_resolution``,
``start_position``, ``bounds``); left out, the parameters' defaults stand.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from asr_common.errors import ConfigError
from asr_common.node_config import node_parameters
from asr_sim_bridge.params import PARAMS, bridge_config
from asr_sim_bridge.sim.builtin_scenes import BUILTIN_SCENES
from asr_sim_bridge.sim.mesh_files import SUPPORTED_SUFFIXES, MeshOptions

_MESH_PARAMS = ('up_axis', 'free_space_resolution', 'start_position', 'bounds')


def add_scene_arguments(parser: argparse.ArgumentParser, *, default: str | None, scene_help: str) -> None:
    """``--scene`` and the options that make a mesh file a scene."""
    parser.add_argument('--scene', default=default, help=scene_help)
    mesh = parser.add_argument_group('mesh-file scenes (sim_bridge parameters of the same names)')
    mesh.add_argument('--up-axis', choices=('x', 'y', 'z', '-x', '-y', '-z'),
                      help='up axis of the file (default z; Habitat GLB: y)')
    mesh.add_argument('--free-space-resolution', type=float, metavar='M',
                      help='metres per free-space voxel (default 0.1, coarsened past 33.5 million voxels)')
    mesh.add_argument('--start-position', type=float, nargs=3, metavar=('X', 'Y', 'Z'),
                      help='start, in the frame after the up-axis turn (default: camera height above the ground '
                           'near the centre)')
    mesh.add_argument('--bounds', type=float, nargs=6, metavar=('X0', 'Y0', 'Z0', 'X1', 'Y1', 'Z1'),
                      help='explore only this box (default: the extent plus 1 m)')


def check_scene(name: str) -> None:
    """ConfigError unless ``name`` is a built-in scene or an existing mesh file of a supported format."""
    if name in BUILTIN_SCENES:
        return
    path = Path(name)
    if path.suffix.lower() not in SUPPORTED_SUFFIXES:
        raise ConfigError(f"--scene '{name}' is neither a built-in scene ({', '.join(BUILTIN_SCENES)}) nor a mesh "
                          f"file ({', '.join(SUPPORTED_SUFFIXES)}).")
    if not path.is_file():
        raise ConfigError(f"--scene '{name}': no such mesh file.")


def mesh_overrides(args: argparse.Namespace) -> list[str]:
    """The mesh options given, as ``sim_bridge:NAME:=VALUE`` overrides."""
    overrides = []
    for name in _MESH_PARAMS:
        value = getattr(args, name, None)
        if value is not None:
            overrides.append(f'sim_bridge:{name}:={list(map(float, value)) if isinstance(value, list) else value}')
    return overrides


def add_bridge_params_argument(parser: argparse.ArgumentParser) -> None:
    """``--param sim_bridge:NAME:=VALUE``: the bridge parameters an episode ran with (others are ignored)."""
    parser.add_argument('--param', action='append', default=[], metavar='sim_bridge:NAME:=VALUE',
                        help="a bridge parameter the episode ran with, as asr_launch took it (repeatable; other "
                             "nodes' are ignored): its scene, up_axis, start_position, bounds, ...")


def bridge_values(args: argparse.Namespace) -> dict:
    """The bridge's parameter values: its defaults, ``--param`` and the mesh options given (no launch file or
    profile sets a mesh option, so these are the values the episode ran with)."""
    overrides = [o for o in getattr(args, 'param', []) if o.startswith('sim_bridge:')] + mesh_overrides(args)
    return node_parameters('sim_bridge', PARAMS, overrides=overrides)


def scene_of(args: argparse.Namespace, *, recorded: str | None) -> str | None:
    """The scene to measure against: ``--scene``, else a ``--param sim_bridge:scene``, else the bag's."""
    given = [o.partition(':=')[2] for o in getattr(args, 'param', []) if o.startswith('sim_bridge:scene:=')]
    name = args.scene or (given[-1] if given else None)
    if name is None and recorded is not None and recorded not in BUILTIN_SCENES and not Path(recorded).suffix:
        raise ConfigError(f"The bag's scene '{recorded}' is not a built-in one but a mesh file's name; give the file "
                          'with --scene FILE, and the options the episode ran with.')
    return name or recorded


def mesh_options_of(args: argparse.Namespace) -> MeshOptions:
    """How the bridge made its mesh-file scene (defaults, ``--param``, the mesh options), for the commands that load
    the scene themselves to measure an episode against it."""
    return bridge_config(bridge_values(args)).mesh
