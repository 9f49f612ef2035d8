"""A node's parameters without starting it: defaults, a launch file's parameter files and values, overrides.

The headless runner configures its cores from the launch file the node graph runs, so an
episode run either way uses the same settings.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

from asr_common.errors import ConfigError
from asr_common.launch_description import NodeSpec, ParamFile, ParamValue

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


def _file_sections(node: str, path: Path, params: Mapping[str, Param]) -> tuple[dict, dict]:
    """A parameter file's values for ``node``: its ``/**`` section and its own, declared parameters only."""
    try:
        document = yaml.safe_load(Path(path).read_text(encoding='utf-8')) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigError(f"Cannot read parameter file '{path}': {exc}") from None
    if not isinstance(document, dict):
        raise ConfigError(f"Parameter file '{path}' must map node names to their ros__parameters.")
    sections = []
    for key in ('/**', node, '/' + node):
        values = (document.get(key) or {}).get('ros__parameters') or {}
        sections.append({k: v for k, v in values.items() if k in params})
    return sections[0], {**sections[1], **sections[2]}


def node_parameters(node: str, params: Mapping[str, Param], *, sources: Sequence[Path | ParamFile | ParamValue] = (),
                    overrides: Sequence[str] = ()) -> dict[str, Any]:
    """The values ``node`` would be given by parameter ``sources`` (files and launch values, in order) and
    ``overrides`` (``NODE:NAME:=VALUE``).

    As rclpy merges them: every file's ``/**`` entries first, then the entries for the node itself (its
    sections and a launch file's values) in order, then the overrides. As in ROS, a file may hold
    parameters the node does not declare; an override may not.
    """
    wildcard: dict[str, Any] = {}
    own: dict[str, Any] = {}
    for source in sources:
        if isinstance(source, ParamValue):
            if source.name in params:  # a string goes to the node as -p text, which ROS reads as YAML
                value = source.value
                own[source.name] = yaml.safe_load(value or "''") if isinstance(value, str) else value
            continue
        every, mine = _file_sections(node, source.path if isinstance(source, ParamFile) else source, params)
        wildcard.update(every)
        own.update(mine)
    for text in overrides:
        target, name, value = split_override(text)
        if target != node:
            continue
        if name not in params:
            raise ConfigError(f"Node '{node}' has no parameter '{name}'.")
        own[name] = value
    values = {name: p.default for name, p in params.items()}
    for name, value in {**wildcard, **own}.items():
        values[name] = _coerce(name, value, params[name].default)
    return values


def launch_parameters(launch: Sequence[NodeSpec], node: str, params: Mapping[str, Param], *,
                      overrides: Sequence[str] = ()) -> dict[str, Any]:
    """The values ``node`` of a loaded launch file runs with (``asr_launch``'s ``--param`` as ``overrides``)."""
    spec = next((s for s in launch if s.name == node), None)
    if spec is None:
        raise ConfigError(f"The launch starts no node '{node}'.")
    return node_parameters(node, params, sources=spec.parameters, overrides=overrides)
