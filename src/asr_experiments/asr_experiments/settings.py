"""The settings of an episode as the node graph runs it: explore.launch.yaml's, with its arguments and overrides.

One list of words says both, as ``asr_launch`` takes them: ``NAME:=VALUE`` is a launch argument
(``profile:=reduced``, ``mode:=ground``) and ``NODE:NAME:=VALUE`` a parameter override (``--param``). The
headless runner reads the launch file itself, so that it runs every node with the parameter files and
values the node graph would give it.
"""

from __future__ import annotations

import argparse
from collections.abc import Iterable, Sequence
from pathlib import Path

from asr_common.errors import ConfigError
from asr_common.launch_description import NodeSpec, load_launch_file
from asr_common.launch_substitutions import package_share

LAUNCH = ('asr_bringup', 'explore.launch.yaml')


def is_argument(word: str) -> bool:
    """``NAME:=VALUE`` (a launch argument) rather than ``NODE:NAME:=VALUE`` (a parameter override)."""
    head, sep, _ = word.partition(':=')
    return bool(sep) and ':' not in head


def split_settings(words: Iterable[str]) -> tuple[dict[str, str], list[str]]:
    """The launch arguments and the parameter overrides of ``words``, each in order."""
    words = list(words)
    arguments = dict(w.split(':=', 1) for w in words if is_argument(w))
    return arguments, [w for w in words if not is_argument(w)]


def launch_file() -> Path:
    """The installed explore.launch.yaml."""
    return package_share(LAUNCH[0]) / 'launch' / LAUNCH[1]


def explore_launch(words: Sequence[str] = ()) -> tuple[list[NodeSpec], list[str]]:
    """explore.launch.yaml loaded with the launch arguments of ``words``, and the overrides among them."""
    arguments, overrides = split_settings(words)
    return load_launch_file(launch_file(), arguments), overrides


def launch_words(words: Sequence[str]) -> list[str]:
    """``words`` as asr_launch's command line: the arguments as they are, each override after ``--param``."""
    arguments, overrides = split_settings(words)
    return [*(f'{k}:={v}' for k, v in arguments.items()), *(w for o in overrides for w in ('--param', o))]


def profiles(kind: str) -> list[str]:
    """The names of the installed profiles (``kind`` profiles) or modes (``modes``)."""
    return sorted(p.stem for p in (package_share(LAUNCH[0]) / 'config' / kind).glob('*.yaml'))


def add_setting_arguments(parser: argparse.ArgumentParser) -> None:
    """``--profile``, ``--mode`` and ``--param``: what asr_launch's ``profile:=``, ``mode:=`` and ``--param`` set."""
    parser.add_argument('--profile', choices=profiles('profiles'),
                        help='the node set\'s profile (config/profiles of asr_bringup; default full, the paper\'s '
                             'setting; reduced: 64x64 frames, one Adam step, 16x16 scoring)')
    parser.add_argument('--mode', choices=profiles('modes'),
                        help='free_flying (default) or ground: a wheeled robot\'s viewpoints (config/modes)')
    parser.add_argument('--param', action='append', default=[], metavar='NODE:NAME:=VALUE',
                        help='override a node parameter, as asr_launch --param does (repeatable)')


def setting_words(args: argparse.Namespace) -> list[str]:
    """The launch arguments given by ``--profile`` and ``--mode``, then the ``--param`` overrides."""
    arguments = [w for w in args.param if is_argument(w)]
    if arguments:
        raise ConfigError(f"--param {arguments[0]} names no node: give the profile and mode with --profile and --mode, "
                          'and node parameters as NODE:NAME:=VALUE.')
    chosen = [f'{name}:={getattr(args, name)}' for name in ('profile', 'mode') if getattr(args, name, None)]
    return [*chosen, *args.param]


def with_setting_words(args: argparse.Namespace) -> argparse.Namespace:
    """``args`` with ``param`` made its ``setting_words``: the words every command hands on."""
    args.param = setting_words(args)
    return args
