"""What a bag holds, as ``ros2 bag info`` prints it (ros2cli is not on PyPI)."""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

from rosbags.highlevel import AnyReader
from rosbags.highlevel.anyreader import AnyReaderError

from asr_common.errors import BagError


class TopicSummary(NamedTuple):
    """One topic of a bag."""

    topic: str
    msgtype: str
    count: int


class BagSummary(NamedTuple):
    """A bag's size, time span and topics."""

    path: Path
    bytes: int
    duration_s: float
    message_count: int
    topics: list[TopicSummary]


def summarize_bag(path: Path | str) -> BagSummary:
    """Read a bag's metadata; raise BagError if it is not a readable bag."""
    path = Path(path)
    try:
        with AnyReader([path]) as reader:
            topics = sorted(TopicSummary(c.topic, c.msgtype, c.msgcount) for c in reader.connections)
            duration = (reader.end_time - reader.start_time) / 1e9 if reader.message_count else 0.0
            count = reader.message_count
    except AnyReaderError as exc:
        raise BagError(f"'{path}' is not a readable bag: {exc}") from None
    size = sum(f.stat().st_size for f in path.iterdir() if f.is_file())
    return BagSummary(path, size, duration, count, topics)


def format_summary(summary: BagSummary) -> str:
    """Human-readable lines for a summary."""
    lines = [
        f'Bag:       {summary.path}',
        f'Size:      {summary.bytes / 2**20:.1f} MiB',
        f'Duration:  {summary.duration_s:.2f} s',
        f'Messages:  {summary.message_count}',
        'Topics:',
    ]
    width = max((len(t.topic) for t in summary.topics), default=0)
    lines += [f'  {t.topic:<{width}}  {t.count:>7}  {t.msgtype}' for t in summary.topics]
    return '\n'.join(lines)
