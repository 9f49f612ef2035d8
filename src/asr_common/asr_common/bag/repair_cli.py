"""``asr_bag_repair``: make a bag left by a killed recorder readable again."""

from __future__ import annotations

import argparse
import sys

from asr_common.bag.repair import repair_bag
from asr_common.errors import BagError


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog='asr_bag_repair',
        description='Repair a rosbag2 MCAP folder whose recorder was killed before closing it. '
        'Complete chunks are kept; the original file stays beside the result as *.mcap.damaged.',
    )
    parser.add_argument('bag', help='the bag folder (holding one .mcap file)')
    args = parser.parse_args(argv)
    try:
        report = repair_bag(args.bag)
    except BagError as exc:
        print(f'asr_bag_repair: {exc}', file=sys.stderr)
        return 1
    tail = 'the file ended cleanly' if report.complete else 'the damaged tail was dropped'
    print(f'Recovered {report.messages} messages on {len(report.counts)} topics ({tail}).')
    for topic, count in sorted(report.counts.items()):
        print(f'  {topic}: {count}')
    print(f'Original kept as {report.damaged_file}.')
    return 0


if __name__ == '__main__':
    sys.exit(main())
