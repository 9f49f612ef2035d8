"""Substitutions of the ROS 2 launch front ends, the subset our launch files use, and the ament index look-ups.

``$(var NAME)``, ``$(find-pkg-share PACKAGE)``, ``$(find-pkg-prefix PACKAGE)``, ``$(env NAME [DEFAULT])`` and
``$(dirname)`` are replaced as ``ros2 launch`` replaces them; any other substitution, or one nested in
another, is refused in one sentence, so that a file never means one thing here and another there.
"""

from __future__ import annotations

import os
import re
from collections.abc import Mapping
from pathlib import Path
from typing import NamedTuple

from asr_common.bag.typestore import ament_prefixes
from asr_common.errors import ConfigError

_SUBSTITUTION = re.compile(r'\$\(([^()]*)\)')
_NESTED = re.compile(r'\$\([^)]*\$\(')
SUBSTITUTIONS = ('var', 'find-pkg-share', 'find-pkg-prefix', 'env', 'dirname')


class Context(NamedTuple):
    """What a launch file's substitutions can see: its folder and its launch configurations (args, lets)."""

    file: Path
    variables: Mapping[str, str]


def package_prefix(package: str, prefixes: list[Path] | None = None) -> Path:
    """The install prefix that holds ``package`` (``<prefix>/share/<package>/package.xml``)."""
    for prefix in prefixes if prefixes is not None else ament_prefixes():
        if (prefix / 'share' / package / 'package.xml').is_file():
            return prefix
    raise ConfigError(f"Package '{package}' is not installed (not found under AMENT_PREFIX_PATH).")


def package_share(package: str, prefixes: list[Path] | None = None) -> Path:
    """``<prefix>/share/<package>`` of an installed package."""
    return package_prefix(package, prefixes) / 'share' / package


def find_executable(package: str, executable: str) -> Path:
    """``<prefix>/lib/<package>/<executable>``, as ``ros2 run`` finds it."""
    for prefix in ament_prefixes():
        candidate = prefix / 'lib' / package / executable
        if candidate.is_file():
            return candidate
    raise ConfigError(f"Package '{package}' has no executable '{executable}' under AMENT_PREFIX_PATH.")


def _one(words: list[str], context: Context) -> str:
    kind, args = words[0], words[1:]
    if kind == 'dirname' and not args:
        return str(context.file.parent)
    if kind in ('find-pkg-share', 'find-pkg-prefix') and len(args) == 1:
        return str(package_share(args[0]) if kind == 'find-pkg-share' else package_prefix(args[0]))
    if kind == 'var' and len(args) == 1:
        if args[0] not in context.variables:
            raise ConfigError(f"Launch file '{context.file}' uses $(var {args[0]}), which no arg or let sets.")
        return context.variables[args[0]]
    if kind == 'env' and len(args) in (1, 2):
        value = os.environ.get(args[0], args[1] if len(args) == 2 else None)
        if value is None:
            raise ConfigError(f"Launch file '{context.file}' uses $(env {args[0]}), which is not set.")
        return value
    raise ConfigError(f"Launch file '{context.file}' uses $({' '.join(words)}); asr_launch knows "
                      f"{', '.join(f'$({s} ...)' for s in SUBSTITUTIONS)} with their arguments.")


def substitute(text: str, context: Context) -> str:
    """``text`` with each ``$(...)`` replaced; ConfigError names an unknown or nested one."""
    if '$(' not in text:
        return text
    result = None if _NESTED.search(text) else _SUBSTITUTION.sub(lambda m: _one(m.group(1).split(), context), text)
    if result is None or '$(' in result:
        raise ConfigError(f"Launch file '{context.file}' nests substitutions in '{text}', which asr_launch "
                          'does not resolve.')
    return result
