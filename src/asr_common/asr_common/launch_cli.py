"""``asr_launch``: start a node set from a YAML launch file, like ``ros2 launch`` (which is not on PyPI)."""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

from asr_common.errors import ConfigError
from asr_common.launch_description import (
    load_launch_file,
    package_share,
    with_parameter,
)
from asr_common.supervisor import Supervisor


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='asr_launch',
        description='Start the nodes of a YAML launch file as separate processes, show their logs, '
        'forward Ctrl-C and stop them all together. Exits non-zero, naming the node, if one dies.',
        epilog='Example: asr_launch asr_sim_bridge demo.yaml --param episode_recorder:output:=bags/demo',
    )
    parser.add_argument('launch', nargs='+', metavar='FILE | PACKAGE FILE',
                        help="a launch file path, or a package and a file in its share/<package>/launch")
    parser.add_argument('--param', action='append', default=[], metavar='NODE:NAME:=VALUE',
                        help='override one parameter of one node (repeatable)')
    parser.add_argument('--stop-timeout', type=float, default=10.0, metavar='S',
                        help='seconds each stop signal (SIGINT, SIGTERM) is given before the next (default 10)')
    parser.add_argument('--dry-run', action='store_true', help='print the command lines and exit')
    return parser


def _launch_path(words: list[str]) -> Path:
    if len(words) == 1:
        return Path(words[0])
    if len(words) == 2:
        return package_share(words[0]) / 'launch' / words[1]
    raise ConfigError('Give a launch file, or a package and a launch file name.')


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        nodes = load_launch_file(_launch_path(args.launch))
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
