"""Node parameters declared from one table, which also serves ``--help`` and ``ros2 param describe``.

No rclpy import: the headless runner and ``--help`` read the same table.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, NamedTuple

if TYPE_CHECKING:
    from collections.abc import Mapping, Sequence


class Param(NamedTuple):
    """A node parameter: its default and what it is for."""

    default: Any
    doc: str
    dynamic_typing: bool = False  # take a value of another type than the default's (converted by the node)


def wants_help(argv: Sequence[str]) -> bool:
    """True when -h or --help comes before any --ros-args."""
    head = list(argv[1:])
    if '--ros-args' in head:
        head = head[: head.index('--ros-args')]
    return '-h' in head or '--help' in head


def help_text(*, executable: str, summary: str, params: Mapping[str, Param]) -> str:
    """Usage, summary and the parameter table of a node."""
    width = max(len(name) for name in params)
    lines = [
        f'usage: {executable} [--ros-args [--params-file FILE] [-p NAME:=VALUE ...] [-r FROM:=TO ...]]',
        '',
        summary,
        '',
        'parameters:',
    ]
    lines += [f'  {name:<{width}}  {p.doc} (default: {p.default!r})' for name, p in params.items()]
    return '\n'.join(lines)


def declare(node: Any, params: Mapping[str, Param]) -> dict[str, Any]:
    """Declare every parameter on ``node``, with its description, and return the values it was given.

    An empty-list default would fix the type to a byte array, so such a parameter is
    dynamically typed (it takes a list of numbers), as is one that asks for it.
    """
    from rcl_interfaces.msg import ParameterDescriptor  # noqa: PLC0415 - a message class; the table stays importable without ROS

    def descriptor(name: str, p: Param) -> ParameterDescriptor:
        return ParameterDescriptor(name=name, description=p.doc, dynamic_typing=p.dynamic_typing or p.default == [])

    return {name: node.declare_parameter(name, p.default, descriptor(name, p)).value for name, p in params.items()}


def current(node: Any, params: Mapping[str, Param]) -> dict[str, Any]:
    """The values the parameters have now (``ros2 param set`` may have changed them since ``declare``)."""
    return {name: node.get_parameter(name).value for name in params}
