"""A node's parameters without starting it: defaults, its YAML file (``/**`` then its own section), overrides.

The headless runner configures its cores from the same files the nodes read, so an
episode run either way uses the same settings.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

from asr_common.errors import ConfigError
from asr_common.launch_description import package_share

if TYPE_CHECKING:
    from collections.abc import Mapping, Sequence

    from asr_common.node_params import Param


def _coerce(name: str, value: Any, default: Any) -> Any:
    if isinstance(default, bool) or isinstance(value, bool):
        if not isinstance(value, bool) or not isinstance(default, bool):
            raise ConfigError(f"Parameter '{name}' must be {type(default).__name__}, not {value!r}.")
        return value
    if isinstance(default, float) and isinstance(value, int):
        return float(value)
    if not isinstance(value, type(default)):
        raise ConfigError(f"Parameter '{name}' must be {type(default).__name__}, not {value!r}.")
    return value


def split_override(text: str) -> tuple[str, str, Any]:
    """'NODE:NAME:=VALUE' as (node, name, value); the value is read as YAML, as ROS reads -p values."""
    head, sep, value = text.partition(':=')
    node, _, name = head.partition(':')
    if not sep or not node or not name:
        raise ConfigError(f"Override '{text}' is not NODE:NAME:=VALUE.")
    return node, name, yaml.safe_load(value) if value else ''


def node_parameters(node: str, params: Mapping[str, Param], *, files: Sequence[Path] = (),
                    overrides: Sequence[str] = ()) -> dict[str, Any]:
    """The values ``node`` would be given by ``files`` and ``overrides``.

    As in ROS, a file may hold parameters the node does not declare; an override may not.
    """
    values = {name: p.default for name, p in params.items()}
    given: dict[str, Any] = {}
    for path in files:
        try:
            document = yaml.safe_load(Path(path).read_text(encoding='utf-8')) or {}
        except (OSError, yaml.YAMLError) as exc:
            raise ConfigError(f"Cannot read parameter file '{path}': {exc}") from None
        for section in ('/**', node):
            section_values = (document.get(section) or {}).get('ros__parameters') or {}
            given.update((k, v) for k, v in section_values.items() if k in params)
    for text in overrides:
        target, name, value = split_override(text)
        if target != node:
            continue
        if name not in params:
            raise ConfigError(f"Node '{node}' has no parameter '{name}'.")
        given[name] = value
    for name, value in given.items():
        values[name] = _coerce(name, value, params[name].default)
    return values


# A ground robot's camera poses, shared by the bridge and the skeleton as explore.yaml gives them.
GROUND_ROBOT_NODES = ('sim_bridge', 'skeleton')


def installed_parameters(node: str, params: Mapping[str, Param], *, package: str, file: str,
                         overrides: Sequence[str] = ()) -> dict[str, Any]:
    """The values ``node`` runs with in explore.yaml: asr_common's ground_robot.yaml (for the nodes that read
    it), ``package``'s installed ``config/file``, then ``overrides``."""
    shared = [package_share('asr_common') / 'config' / 'ground_robot.yaml'] if node in GROUND_ROBOT_NODES else []
    return node_parameters(node, params, files=[*shared, package_share(package) / 'config' / file],
                           overrides=overrides)
