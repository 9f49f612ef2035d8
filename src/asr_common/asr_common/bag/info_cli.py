"""``asr_bag_info``: print what a recorded bag holds."""

from __future__ import annotations

import argparse
import sys

from asr_common.bag.info import format_summary, summarize_bag
from asr_common.errors import BagError


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog='asr_bag_info',
        description="Print a rosbag2 bag's size, start, end and duration, and per topic its type, message count, "
                    'mean rate and first and last message time (ros2 bag info with rates).',
    )
    parser.add_argument('bag', nargs='+', help='bag folder(s)')
    args = parser.parse_args(argv)
    status = 0
    for bag in args.bag:
        try:
            print(format_summary(summarize_bag(bag)))
        except BagError as exc:
            print(f'asr_bag_info: {exc}', file=sys.stderr)
            status = 2
    return status


if __name__ == '__main__':
    sys.exit(main())
