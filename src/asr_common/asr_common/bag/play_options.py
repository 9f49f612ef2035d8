"""``asr_bag_play``'s command line, modelled on ``ros2 bag play``'s."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple

from asr_common.bag.playback import TopicFilter, parse_remaps
from asr_common.node_params import Param

if TYPE_CHECKING:
    from collections.abc import Mapping, Sequence

DEFAULT_CLOCK_HZ = 40.0  # ros2 bag play's --clock default


class PlayOptions(NamedTuple):
    """Everything one playback is asked to do."""

    bag: Path
    rate: float
    loop: bool
    start_offset_s: float
    duration_s: float | None
    selection: TopicFilter
    remaps: dict[str, str]
    clock_hz: float
    start_paused: bool
    delay_s: float
    wait_for: tuple[tuple[str, int], ...]  # (topic, subscribers to wait for)
    qos_depth: int
    progress: bool


# ROS parameters of the player node and the options they stand for, so that a launch file or a
# parameter file sets what the command line sets (a parameter given wins over the option).
PARAMETER_OPTIONS = {
    'bag': '', 'rate': '--rate', 'loop': '--loop', 'start_offset': '--start-offset', 'duration': '--duration',
    'topics': '--topics', 'regex': '--regex', 'exclude_topics': '--exclude-topics',
    'exclude_regex': '--exclude-regex', 'remap': '--remap', 'clock': '--clock', 'start_paused': '--start-paused',
    'delay': '--delay', 'wait_for': '--wait-for', 'qos_depth': '--qos-depth',
}


def parameter_argv(values: Mapping[str, object]) -> list[str]:
    """Command-line words for the parameters that were given (``PARAMETER_OPTIONS``' names), the bag aside."""
    words: list[str] = []
    for name, value in values.items():
        option = PARAMETER_OPTIONS[name]
        if name == 'bag':
            continue
        if isinstance(value, bool):
            words += [option] if value else []
        elif isinstance(value, (list, tuple)):
            items = [str(v) for v in value if str(v)]
            words += [option, *items] if items else []
        else:
            words += [option, str(value)]
    return words


def _wait_for(text: str) -> tuple[str, int]:
    topic, sep, count = text.partition('@')
    if not topic or (sep and not count.isdigit()) or (sep and int(count) < 1):
        raise argparse.ArgumentTypeError(f"'{text}' is not TOPIC or TOPIC@N with N at least 1")
    return (topic if topic.startswith('/') else f'/{topic}', int(count) if sep else 1)


def _positive(text: str) -> float:
    value = float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f'{text} is not above 0')
    return value


def _not_negative(text: str) -> float:
    value = float(text)
    if not value >= 0:
        raise argparse.ArgumentTypeError(f'{text} is below 0')
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='asr_bag_play',
        description="Play a rosbag2 bag (MCAP or SQLite 3 folder) back over DDS as 'ros2 bag play' does: raw CDR, "
                    'recorded QoS, latched messages first. Services ~/pause, ~/resume, ~/toggle_paused, '
                    '~/play_next, ~/is_paused (std_srvs/srv/Trigger). ROS arguments follow --ros-args.',
    )
    parser.add_argument('bag', type=Path, nargs='?', default=None, help='bag folder (or -p bag:=PATH after --ros-args)')
    parser.add_argument('-r', '--rate', type=_positive, default=1.0, help='playback speed factor (default 1.0)')
    parser.add_argument('-l', '--loop', action='store_true', help='play again from the start offset when done')
    parser.add_argument('--start-offset', type=_not_negative, default=0.0, metavar='S',
                        help='start S seconds into the bag')
    parser.add_argument('--duration', type=_positive, default=None, metavar='S', help='play S seconds of the bag')
    parser.add_argument('--topics', nargs='+', default=[], metavar='TOPIC', help='play only these topics')
    parser.add_argument('-e', '--regex', default='', help='play topics matching this regular expression too')
    parser.add_argument('-x', '--exclude-regex', default='', help='leave out topics matching this expression')
    parser.add_argument('--exclude-topics', nargs='+', default=[], metavar='TOPIC', help='leave out these topics')
    parser.add_argument('--remap', nargs='+', default=[], metavar='OLD:=NEW', help='publish OLD under NEW')
    parser.add_argument('--clock', nargs='?', type=_positive, const=DEFAULT_CLOCK_HZ, default=0.0, metavar='HZ',
                        help=f"publish /clock from the bag's time at HZ (default {DEFAULT_CLOCK_HZ:g}); "
                             'run the nodes with use_sim_time')
    parser.add_argument('-p', '--start-paused', action='store_true', help='start paused (~/resume, ~/play_next)')
    parser.add_argument('-d', '--delay', type=_not_negative, default=0.0, metavar='S',
                        help='wait S seconds before playing')
    parser.add_argument('--wait-for', nargs='+', type=_wait_for, default=[], metavar='TOPIC[@N]',
                        help='start playing once each of these topics has a subscriber (N subscribers)')
    parser.add_argument('--qos-depth', type=int, default=100,
                        help='history depth of every publisher (default 100, as the simulated bridge offers)')
    parser.add_argument('--progress', action=argparse.BooleanOptionalAction, default=None,
                        help='show a progress bar (default: when stderr is a terminal)')
    return parser


def parameter_table() -> dict[str, Param]:
    """The player's ROS parameters with the defaults and help of the options they stand for."""
    actions = {option: action for action in build_parser()._actions for option in action.option_strings}
    table = {'bag': Param('', 'bag folder to play (the command line\'s first argument)')}
    for name, option in PARAMETER_OPTIONS.items():
        if name != 'bag':
            action = actions[option]
            table[name] = Param(action.default if action.default is not None else '', action.help or '')
    return table


def parse_play_options(argv: Sequence[str], parameters: Mapping[str, object] | None = None) -> PlayOptions:
    """Parse the command line, then the ROS parameters given over it; argparse exits 2 with its message on a bad one."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if parameters:
        bag = parameters.get('bag') or args.bag
        args = parser.parse_args([*([str(bag)] if bag else []), *parameter_argv(parameters)], namespace=args)
    if args.bag is None:
        parser.error('no bag given: name it first, or as the parameter bag (--ros-args -p bag:=PATH)')
    if args.qos_depth < 1:
        parser.error('--qos-depth must be at least 1')
    try:
        remaps = parse_remaps(args.remap)
    except ValueError as exc:
        parser.error(str(exc))
    return PlayOptions(
        bag=args.bag, rate=args.rate, loop=args.loop, start_offset_s=args.start_offset, duration_s=args.duration,
        selection=TopicFilter(tuple(args.topics), args.regex, tuple(args.exclude_topics), args.exclude_regex),
        remaps=remaps, clock_hz=args.clock, start_paused=args.start_paused, delay_s=args.delay,
        wait_for=tuple(args.wait_for), qos_depth=args.qos_depth, progress=args.progress,
    )
