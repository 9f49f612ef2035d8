"""ROS 2 YAML launch files, the subset ``asr_launch`` runs: which processes, with which parameters (no rclpy).

A launch file is in the ROS 2 YAML front end's format, so that ``ros2 launch`` runs it unchanged::

    launch:
      - arg: {name: profile, default: full, description: "..."}
      - let: {name: asr_stop_last, value: episode_recorder}   # asr_launch: stopped after the others
      - node:
          pkg: asr_common
          exec: episode_recorder
          name: episode_recorder
          param:
            - from: $(find-pkg-share asr_bringup)/config/profiles/$(var profile).yaml
            - {name: qos_depth, value: 200}
          remap: [{from: plan, to: advice/plan}]
          on_exit: shutdown                                     # its exit ends the launch
      - executable: {cmd: "python3 $(dirname)/helper.py", name: helper}

Each node becomes ``<prefix>/lib/<pkg>/<exec> <args> --ros-args -r __node:=<name> --params-file ...
-p <name>:<param>:=<value> -r <from>:=<to> <ros_args>``, which a user can run by hand. What ``ros2 launch``
would read but this launcher does not run (include, group, respawn, conditions, namespaces, ...) is
refused in one sentence that names it. ``asr_stop_last`` is an ordinary launch configuration to
``ros2 launch``, which stops every process at once.
"""

from __future__ import annotations

import shlex
from collections.abc import Mapping
from pathlib import Path
from typing import Any, NamedTuple

import yaml

from asr_common.errors import ConfigError
from asr_common.launch_substitutions import Context, find_executable, package_share, substitute

STOP_LAST = 'asr_stop_last'  # a let: comma-separated names of the nodes stopped after every other one

# The keys the ROS 2 launch front ends (Jazzy: launch's ExecuteProcess, DeclareLaunchArgument and
# SetLaunchConfiguration, launch_ros's Node) read of each entity; any other key is an error there.
FRONT_END_KEYS = {
    'node': frozenset({'pkg', 'exec', 'name', 'namespace', 'exec_name', 'node-name', 'args', 'ros_args', 'param',
                       'remap', 'cwd', 'launch-prefix', 'output', 'respawn', 'respawn_delay', 'shell', 'env',
                       'on_exit', 'if', 'unless'}),
    'executable': frozenset({'cmd', 'cwd', 'name', 'launch-prefix', 'output', 'respawn', 'respawn_delay', 'shell',
                             'env', 'on_exit', 'if', 'unless'}),
    'arg': frozenset({'name', 'default', 'description', 'if', 'unless'}),
    'let': frozenset({'name', 'value', 'if', 'unless'}),
}
SUPPORTED_KEYS = {
    'node': frozenset({'pkg', 'exec', 'name', 'args', 'ros_args', 'param', 'remap', 'output', 'on_exit'}),
    'executable': frozenset({'cmd', 'name', 'output', 'on_exit'}),
    'arg': frozenset({'name', 'default', 'description'}),
    'let': frozenset({'name', 'value'}),
}


class ParamFile(NamedTuple):
    """A node's ``param: {from: FILE}``."""

    path: Path


class ParamValue(NamedTuple):
    """A node's ``param: {name: NAME, value: VALUE}``."""

    name: str
    value: Any


class NodeSpec(NamedTuple):
    """One process of a launch: its label, command line, whether it ends the launch, whether it stops after the rest."""

    name: str
    argv: tuple[str, ...]
    required: bool
    stop_last: bool = False  # a recorder: it keeps receiving until every other node has stopped
    package: str = ''  # '' for an executable entry
    parameters: tuple[ParamFile | ParamValue, ...] = ()


class LaunchArg(NamedTuple):
    """A declared launch argument."""

    name: str
    default: str | None
    description: str


def read_entities(path: Path | str) -> list[tuple[str, dict]]:
    """The ``launch:`` list of a file as (entity type, attributes); ConfigError with one sentence otherwise."""
    path = Path(path)
    try:
        document = yaml.safe_load(path.read_text(encoding='utf-8'))
    except OSError as exc:
        raise ConfigError(f"Cannot read launch file '{path}': {exc.strerror}.") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"Launch file '{path}' is not valid YAML: {exc}".rstrip('.') + '.') from None
    if not isinstance(document, dict) or set(document) != {'launch'} or not isinstance(document['launch'], list):
        raise ConfigError(f"Launch file '{path}' must hold one key, 'launch', with a list of entities "
                          '(the ROS 2 YAML launch format).')
    entities = []
    for index, entry in enumerate(document['launch']):
        if not isinstance(entry, dict) or len(entry) != 1 or not isinstance(next(iter(entry.values())), dict):
            raise ConfigError(f"Launch file '{path}': entity {index + 1} must be one key (node, executable, arg "
                              'or let) holding a mapping.')
        kind, attributes = next(iter(entry.items()))
        _check_keys(path, kind, attributes)
        entities.append((kind, attributes))
    return entities


def _check_keys(path: Path, kind: str, attributes: dict) -> None:
    label = f"{kind} '{attributes.get('name', attributes.get('exec', '?'))}'"
    if kind not in SUPPORTED_KEYS:
        raise ConfigError(f"Launch file '{path}' has a '{kind}' entity; asr_launch runs node, executable, arg and "
                          'let entities only.')
    unknown = set(attributes) - FRONT_END_KEYS[kind]
    if unknown:
        raise ConfigError(f"Launch file '{path}': {label} has {', '.join(sorted(unknown))}, which the ROS 2 launch "
                          'front end does not know.')
    unsupported = set(attributes) - SUPPORTED_KEYS[kind]
    if unsupported:
        raise ConfigError(f"Launch file '{path}': {label} uses {', '.join(sorted(unsupported))}, which asr_launch "
                          'does not support.')


def declared_arguments(path: Path | str) -> list[LaunchArg]:
    """The arguments a launch file declares, in order."""
    return [LaunchArg(str(a['name']), None if a.get('default') is None else str(a['default']),
                      str(a.get('description', ''))) for kind, a in read_entities(path) if kind == 'arg']


def load_launch_file(path: Path | str, arguments: Mapping[str, str] | None = None) -> list[NodeSpec]:
    """The processes of a launch file given ``arguments`` (NAME -> value, as ``NAME:=value`` on the command line)."""
    path = Path(path).absolute()
    given = dict(arguments or {})
    entities = read_entities(path)
    declared = [str(a.get('name')) for kind, a in entities if kind == 'arg']
    undeclared = sorted(set(given) - set(declared))
    if undeclared:
        choices = ', '.join(declared) if declared else 'none'
        raise ConfigError(f"Launch file '{path.name}' declares no argument '{undeclared[0]}' (it declares: {choices}).")
    variables: dict[str, str] = {}
    nodes: list[NodeSpec] = []
    for kind, attributes in entities:
        context = Context(path, variables)
        if kind == 'arg':
            variables[attributes['name']] = _argument(path, attributes, given, context)
        elif kind == 'let':
            variables[str(attributes['name'])] = substitute(str(attributes.get('value', '')), context)
        else:
            nodes.append((_node if kind == 'node' else _executable)(attributes, context))
    return _with_stop_last(path, nodes, variables.get(STOP_LAST, ''))


def _argument(path: Path, attributes: dict, given: Mapping[str, str], context: Context) -> str:
    name = attributes['name']
    if name in given:
        return given[name]
    if attributes.get('default') is None:
        raise ConfigError(f"Launch file '{path.name}' needs the argument '{name}' ({name}:=...): "
                          f"{attributes.get('description', 'it has no default')}.")
    return substitute(str(attributes['default']), context)


def _with_stop_last(path: Path, nodes: list[NodeSpec], names_text: str) -> list[NodeSpec]:
    names = [n.strip() for n in names_text.split(',') if n.strip()]
    labels = [n.name for n in nodes]
    duplicates = sorted({n for n in labels if labels.count(n) > 1})
    if duplicates:
        raise ConfigError(f"Launch file '{path}' names node '{duplicates[0]}' twice.")
    if not nodes:
        raise ConfigError(f"Launch file '{path}' starts no node.")
    missing = [n for n in names if n not in labels]
    if missing:
        raise ConfigError(f"Launch file '{path}' stops '{missing[0]}' last ({STOP_LAST}), but starts no such node.")
    return [n._replace(stop_last=n.name in names) for n in nodes]


def _required(attributes: dict, label: str) -> bool:
    on_exit = attributes.get('on_exit')
    if on_exit not in (None, 'shutdown'):
        raise ConfigError(f"Node '{label}': on_exit must be 'shutdown' (the only action asr_launch runs), "
                          f'not {on_exit!r}.')
    output = attributes.get('output', 'screen')
    if output not in ('screen', 'log', 'both'):
        raise ConfigError(f"Node '{label}': output must be screen, log or both, not {output!r}.")
    return on_exit == 'shutdown'


def _node(attributes: dict, context: Context) -> NodeSpec:
    if not isinstance(attributes.get('pkg'), str) or not isinstance(attributes.get('exec'), str):
        raise ConfigError(f"Launch file '{context.file}': a node needs pkg and exec.")
    package, executable = substitute(attributes['pkg'], context), substitute(attributes['exec'], context)
    name = substitute(str(attributes.get('name', executable)), context)
    parameters = tuple(_parameter(item, name, context) for item in _items(attributes, 'param', name))
    ros_args = ['-r', f'__node:={name}']  # the label is the node's name, as ros2 launch's name makes it
    for source in parameters:
        ros_args += (['--params-file', str(source.path)] if isinstance(source, ParamFile)
                     else ['-p', f'{name}:{source.name}:={_value_text(source.value)}'])
    for remap in _items(attributes, 'remap', name):
        if set(remap) != {'from', 'to'}:
            raise ConfigError(f"Node '{name}': each remap needs from and to, nothing else.")
        ros_args += ['-r', f"{substitute(str(remap['from']), context)}:={substitute(str(remap['to']), context)}"]
    ros_args += shlex.split(substitute(str(attributes.get('ros_args', '')), context))
    argv = [str(find_executable(package, executable)), *shlex.split(substitute(str(attributes.get('args', '')),
                                                                                context)), '--ros-args', *ros_args]
    return NodeSpec(name, tuple(argv), _required(attributes, name), package=package, parameters=parameters)


def _items(attributes: dict, key: str, label: str) -> list[dict]:
    items = attributes.get(key) or []
    if not isinstance(items, list) or not all(isinstance(i, dict) for i in items):
        raise ConfigError(f"Node '{label}': {key} must be a list of mappings.")
    return items


def _parameter(item: dict, node: str, context: Context) -> ParamFile | ParamValue:
    if set(item) == {'from'}:
        path = Path(substitute(str(item['from']), context))
        if not path.is_file():
            raise ConfigError(f"Node '{node}': parameter file '{path}' does not exist.")
        return ParamFile(path)
    if set(item) == {'name', 'value'}:
        value = item['value']
        return ParamValue(str(item['name']), substitute(value, context) if isinstance(value, str) else value)
    raise ConfigError(f"Node '{node}': each param is either {{from: FILE}} or {{name: NAME, value: VALUE}} "
                      f'(asr_launch reads no nested parameters), not {item!r}.')


def _value_text(value: Any) -> str:
    """A value as ROS reads ``-p NAME:=VALUE`` (YAML); strings go as written, as ros2 launch's do."""
    if isinstance(value, str):
        return value
    return yaml.safe_dump(value, default_flow_style=True, width=10**9).strip().removesuffix('...').strip()


def _executable(attributes: dict, context: Context) -> NodeSpec:
    if not isinstance(attributes.get('cmd'), str) or not attributes['cmd'].strip():
        raise ConfigError(f"Launch file '{context.file}': an executable needs a non-empty cmd.")
    argv = shlex.split(substitute(attributes['cmd'], context))
    name = substitute(str(attributes.get('name', Path(argv[0]).name)), context)
    return NodeSpec(name, tuple(argv), _required(attributes, name))


def launch_path(words: list[str]) -> Path:
    """A launch file given as a path, or as a package and a file in its ``share/<package>/launch``."""
    if len(words) == 1:
        return Path(words[0])
    if len(words) == 2:
        return package_share(words[0]) / 'launch' / words[1]
    raise ConfigError('Give a launch file, or a package and a launch file name.')


def with_parameter(nodes: list[NodeSpec], override: str) -> list[NodeSpec]:
    """Apply ``NODE:NAME:=VALUE`` to that node's command line as ``-p NODE:NAME:=VALUE``, after everything else.

    The override names the node: a node-specific entry of a parameter file beats a plain
    ``-p NAME:=VALUE``, which rcl files under ``/**``.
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
