"""``asr_launch``: start the nodes of a ROS 2 YAML launch file, like ``ros2 launch`` (which is not on PyPI)."""

from __future__ import annotations

import argparse
import signal
import sys

from asr_common.errors import ConfigError
from asr_common.launch_description import declared_arguments, launch_path, load_launch_file, with_parameter
from asr_common.supervisor import Supervisor


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='asr_launch',
        description='Start the nodes of a ROS 2 YAML launch file as separate processes, show their logs, '
        'forward Ctrl-C and stop them all together (the asr_stop_last ones after the rest). Exits non-zero, '
        'naming the node, if one dies.',
        epilog='Example: asr_launch asr_bringup explore.launch.yaml profile:=reduced '
               '--param sim_bridge:scene:=two_room',
    )
    parser.add_argument('launch', nargs='+', metavar='FILE | PACKAGE FILE [NAME:=VALUE ...]',
                        help='a launch file path, or a package and a file in its share/<package>/launch, then its '
                             'launch arguments as NAME:=VALUE (as ros2 launch takes them)')
    parser.add_argument('--param', action='append', default=[], metavar='NODE:NAME:=VALUE',
                        help='override one parameter of one node, over every file and value of the launch '
                             '(repeatable)')
    parser.add_argument('--stop-timeout', type=float, default=10.0, metavar='S',
                        help='seconds each stop signal (SIGINT, SIGTERM) is given before the next (default 10)')
    parser.add_argument('--dry-run', action='store_true', help='print the command lines and exit')
    parser.add_argument('-s', '--show-args', action='store_true', help="list the launch file's arguments and exit")
    return parser


def split_words(words: list[str]) -> tuple[list[str], dict[str, str]]:
    """The launch file's words and its ``NAME:=VALUE`` arguments."""
    files = [w for w in words if ':=' not in w]
    arguments = dict(w.split(':=', 1) for w in words if ':=' in w)
    return files, arguments


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_intermixed_args(argv)  # launch arguments may come after the options too
    try:
        files, arguments = split_words(args.launch)
        path = launch_path(files)
        if args.show_args:
            for declared in declared_arguments(path):
                default = 'required' if declared.default is None else f"default '{declared.default}'"
                print(f"'{declared.name}': {declared.description} ({default})")
            return 0
        nodes = load_launch_file(path, arguments)
        for override in args.param:
            nodes = with_parameter(nodes, override)
    except ConfigError as exc:
        print(f'asr_launch: {exc}', file=sys.stderr)
        return 2
    if args.dry_run:
        for node in nodes:
            print(f"{node.name}: {' '.join(node.argv)}")
        return 0
    supervisor = Supervisor(nodes, stop_timeout=args.stop_timeout)
    signal.signal(signal.SIGINT, supervisor.request_stop)
    signal.signal(signal.SIGTERM, supervisor.request_stop)
    result = supervisor.run()
    if result.failed:
        supervisor.say(f"failed: {', '.join(result.failed)}")
    return result.returncode


if __name__ == '__main__':
    sys.exit(main())
