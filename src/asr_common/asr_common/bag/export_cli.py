"""``asr_bag_export``: a recorded bag as PNG or MP4, 3DGS PLY, JSON and CSV files, or its frames as a dataset."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from tqdm import tqdm

from asr_common.bag.dataset import export_dataset
from asr_common.bag.export import ExportOptions, ImageFormat, export_bag
from asr_common.bag.frames import FrameTopics
from asr_common.bag.reading import open_bag
from asr_common.cli import run_command
from asr_common.errors import ConfigError


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='asr_bag_export',
        description='Export a rosbag2 bag: images as PNG files or one MP4 per topic (depth colour-mapped), every '
                    'Gaussians cloud as a 3DGS PLY, graphs, paths, markers and BEV images as JSON per message, '
                    'every other topic (decision records, episode status, poses, ...) as one CSV. With --dataset: '
                    'the rectified frames as a capture for GPU 3DGS and NeRF tools (nerfstudio\'s transforms.json, '
                    '16-bit depth PNGs in millimetres, a TUM trajectory).',
    )
    parser.add_argument('bag', type=Path, help='bag folder')
    parser.add_argument('-o', '--output', type=Path, default=None,
                        help='new or empty folder to write into (default: BAG_export, or BAG_dataset, beside the bag)')
    parser.add_argument('--topics', nargs='+', default=[], metavar='TOPIC', help='export only these topics')
    parser.add_argument('--every', type=int, default=1, metavar='N', help="every N-th message of each topic")
    parser.add_argument('--images', choices=[f.value for f in ImageFormat], default='png', help='image format')
    parser.add_argument('--fps', type=float, default=None, help="MP4 frame rate (default: the topic's mean rate)")
    parser.add_argument('--depth-max', type=float, default=5.0, metavar='M',
                        help='metres mapped to the top of the depth colour map (default 5)')
    parser.add_argument('--dataset', action='store_true',
                        help="write the frames (colour, depth, camera info and camera pose paired as the mapping node "
                             "pairs them) as images/, depth/, transforms.json and trajectory.tum instead")
    parser.add_argument('--frame-topics', nargs=4, default=list(FrameTopics()),
                        metavar=('COLOUR', 'DEPTH', 'INFO', 'POSE'),
                        help="with --dataset: the frames' topics (default: the recorder's, %(default)s)")
    parser.add_argument('--progress', action=argparse.BooleanOptionalAction, default=None,
                        help='show a progress bar (default: when stderr is a terminal)')
    return parser


def _export_dataset(args: argparse.Namespace, output: Path) -> None:
    if args.topics:
        raise ConfigError('--topics does not go with --dataset; --frame-topics names the frames\' four topics.')
    topics = FrameTopics(*args.frame_topics)
    with open_bag(args.bag) as reader:
        total = sum(c.msgcount for c in reader.connections if c.topic == topics.colour)
    with tqdm(total=total, unit='frame', desc='dataset', disable=_hidden(args)) as bar:
        summary = export_dataset(args.bag, output, topics=topics, every=args.every, on_frame=bar.update)
    for reason in summary.dropped[:5]:
        print(f'dropped: {reason}')
    if len(summary.dropped) > 5:
        print(f'dropped: {len(summary.dropped) - 5} more')
    print(f'Wrote {summary.frames} frames under {output} (transforms.json, trajectory.tum)')


def _hidden(args: argparse.Namespace) -> bool | None:
    return None if args.progress is None else not args.progress


def _export(args: argparse.Namespace) -> None:
    output = args.output or args.bag.with_name(f'{args.bag.name}_{"dataset" if args.dataset else "export"}')
    if args.dataset:
        _export_dataset(args, output)
        return
    options = ExportOptions(output=output, topics=tuple(args.topics), every=args.every,
                            images=ImageFormat(args.images), fps=args.fps, depth_max_m=args.depth_max)
    with open_bag(args.bag) as reader:
        total = reader.message_count
    with tqdm(total=total, unit='msg', desc='export', disable=_hidden(args)) as bar:
        summary = export_bag(args.bag, options, on_message=bar.update)
    for topic, count in sorted(summary.written.items()):
        print(f'{topic}: {count} messages written ({summary.formats[topic]})')
    for topic, reason in sorted(summary.skipped.items()):
        print(f'{topic}: skipped, {reason}')
    print(f'Wrote {sum(summary.written.values())} messages under {output}')


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return run_command('asr_bag_export', lambda: _export(args))


if __name__ == '__main__':
    sys.exit(main())
