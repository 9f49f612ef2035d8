"""Launch files: which nodes to start, with which parameter files (no rclpy, no ros2 launch).

A launch file is YAML::

    nodes:
      - name: episode_recorder              # label in the logs and in error messages
        package: asr_common                 # runs <prefix>/lib/<package>/<executable>
        executable: episode_recorder
        parameters: [package://asr_common/config/recorder.yaml]   # or paths relative to this file
        arguments: ["-p", "qos_depth:=200"]  # extra --ros-args
        required: false                      # true: its exit ends the launch
        stop_last: true                      # stopped after every other node (a recorder)
      - name: helper
        command: [python3, helper.py]       # instead of package/executable

Each node becomes ``<exe> --ros-args --params-file P ... <arguments>``, which a
user on a full ROS install can run by hand just the same.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import NamedTuple

import yaml

from asr_common.bag.typestore import ament_prefixes
from asr_common.errors import ConfigError

PACKAGE_SCHEME = 'package://'
_KEYS = {'name', 'package', 'executable', 'command', 'parameters', 'arguments', 'required', 'stop_last'}


class NodeSpec(NamedTuple):
    """One process of a launch: its label, command line, whether it ends the launch, whether it stops after the rest."""

    name: str
    argv: tuple[str, ...]
    required: bool
    stop_last: bool = False  # a recorder: it keeps receiving until every other node has stopped


def package_share(package: str, prefixes: list[Path] | None = None) -> Path:
    """``<prefix>/share/<package>`` of an installed package."""
    for prefix in prefixes if prefixes is not None else ament_prefixes():
        share = prefix / 'share' / package
        if (share / 'package.xml').is_file():
            return share
    raise ConfigError(f"Package '{package}' is not installed (not found under AMENT_PREFIX_PATH).")


def resolve_path(text: str, *, base: Path) -> Path:
    """A ``package://pkg/rel`` or relative path (to ``base``) as an existing file."""
    if text.startswith(PACKAGE_SCHEME):
        package, _, rest = text[len(PACKAGE_SCHEME):].partition('/')
        path = package_share(package) / rest
    else:
        path = Path(os.path.normpath(base / text))
    if not path.is_file():
        raise ConfigError(f"File '{text}' does not exist (looked for {path}).")
    return path


def find_executable(package: str, executable: str) -> Path:
    """``<prefix>/lib/<package>/<executable>``, as ``ros2 run`` finds it."""
    for prefix in ament_prefixes():
        candidate = prefix / 'lib' / package / executable
        if candidate.is_file():
            return candidate
    raise ConfigError(f"Package '{package}' has no executable '{executable}' under AMENT_PREFIX_PATH.")


def _node_spec(entry: object, *, base: Path, index: int) -> NodeSpec:
    if not isinstance(entry, dict) or not isinstance(entry.get('name'), str):
        raise ConfigError(f'Node entry {index + 1} must be a mapping with a name.')
    name = entry['name']
    unknown = set(entry) - _KEYS
    if unknown:
        raise ConfigError(f"Node '{name}' has unknown keys: {', '.join(sorted(unknown))}.")
    if 'command' in entry:
        command = entry['command']  # any program; ROS nodes among them keep their own name
        if not isinstance(command, list) or not command or not all(isinstance(c, str) for c in command):
            raise ConfigError(f"Node '{name}': command must be a non-empty list of strings.")
        argv = [resolve_command_word(c, base=base) for c in command]
        ros_args = []
    elif isinstance(entry.get('package'), str) and isinstance(entry.get('executable'), str):
        argv = [str(find_executable(entry['package'], entry['executable']))]
        ros_args = ['-r', f'__node:={name}']  # the label is the node's name, as ros2 launch's name= makes it
    else:
        raise ConfigError(f"Node '{name}' needs either package and executable, or command.")
    for param in entry.get('parameters', []) or []:
        ros_args += ['--params-file', str(resolve_path(str(param), base=base))]
    arguments = entry.get('arguments', []) or []
    if not all(isinstance(a, str) for a in arguments):
        raise ConfigError(f"Node '{name}': arguments must be strings.")
    ros_args += arguments
    if ros_args:
        argv += ['--ros-args', *ros_args]
    return NodeSpec(name, tuple(argv), bool(entry.get('required', False)), bool(entry.get('stop_last', False)))


def resolve_command_word(word: str, *, base: Path) -> str:
    """Paths in a command that exist relative to the launch file are made absolute."""
    candidate = base / word  # no resolve(): a venv's python must stay the venv's symlink
    return os.path.normpath(candidate) if ('/' in word and candidate.exists()) else word


def load_launch_file(path: Path | str) -> list[NodeSpec]:
    """Parse and validate a launch file; raise ConfigError with one clear sentence."""
    path = Path(path)
    try:
        document = yaml.safe_load(path.read_text(encoding='utf-8'))
    except OSError as exc:
        raise ConfigError(f"Cannot read launch file '{path}': {exc.strerror}.") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"Launch file '{path}' is not valid YAML: {exc}".rstrip('.') + '.') from None
    if not isinstance(document, dict) or not isinstance(document.get('nodes'), list) or not document['nodes']:
        raise ConfigError(f"Launch file '{path}' must hold a non-empty 'nodes' list.")
    nodes = [_node_spec(e, base=path.parent, index=i) for i, e in enumerate(document['nodes'])]
    names = [n.name for n in nodes]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise ConfigError(f"Launch file '{path}' names node '{duplicates[0]}' twice.")
    return nodes


def with_parameter(nodes: list[NodeSpec], override: str) -> list[NodeSpec]:
    """Apply ``NODE:NAME:=VALUE`` to that node's command line as ``-p NODE:NAME:=VALUE``.

    The override names the node: rcl lets a node-specific entry of a parameter file
    beat a plain ``-p NAME:=VALUE`` when the file also has a ``/**`` section.
    """
    node, sep, assignment = override.partition(':')
    if not sep or ':=' not in assignment:
        raise ConfigError(f"Parameter override '{override}' must look like NODE:NAME:=VALUE.")
    if node not in {n.name for n in nodes}:
        raise ConfigError(f"Parameter override '{override}' names no node of this launch.")
    result = []
    for spec in nodes:
        if spec.name == node:
            scoped = f'{node}:{assignment}'
            extra = ('-p', scoped) if '--ros-args' in spec.argv else ('--ros-args', '-p', scoped)
            spec = spec._replace(argv=spec.argv + extra)
        result.append(spec)
    return result
