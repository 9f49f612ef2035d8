"""What a bag holds, as ``ros2 bag info`` prints it (ros2cli is not on PyPI), with each topic's rate and span."""

from __future__ import annotations

from datetime import datetime, timezone
from pathlib import Path
from typing import NamedTuple

from asr_common.bag.reading import open_bag

_NS = 1e9


class TopicSummary(NamedTuple):
    """One topic of a bag: its messages' count, mean rate and the first and last log times (s after the bag's start)."""

    topic: str
    msgtype: str
    count: int
    rate_hz: float
    first_s: float
    last_s: float


class BagSummary(NamedTuple):
    """A bag's size, time span and topics."""

    path: Path
    bytes: int
    start_ns: int
    duration_s: float
    message_count: int
    topics: list[TopicSummary]


def summarize_bag(path: Path | str) -> BagSummary:
    """Read a bag's metadata and its messages' log times; raise BagError if it is not a readable bag."""
    path = Path(path)
    with open_bag(path) as reader:
        start = reader.start_time if reader.message_count else 0
        stamps: dict[int, list[int]] = {c.id: [] for c in reader.connections}
        for connection, stamp, _ in reader.messages():
            stamps[connection.id].append(stamp)
        topics = sorted(_topic_summary(c.topic, c.msgtype, stamps[c.id], start) for c in reader.connections)
        duration = (reader.end_time - reader.start_time) / _NS if reader.message_count else 0.0
        count = reader.message_count
    size = sum(f.stat().st_size for f in path.iterdir() if f.is_file())
    return BagSummary(path, size, start, duration, count, topics)


def _topic_summary(topic: str, msgtype: str, stamps: list[int], start_ns: int) -> TopicSummary:
    if not stamps:
        return TopicSummary(topic, msgtype, 0, 0.0, float('nan'), float('nan'))
    first, last = min(stamps), max(stamps)
    rate = (len(stamps) - 1) / ((last - first) / _NS) if last > first else 0.0
    return TopicSummary(topic, msgtype, len(stamps), rate, (first - start_ns) / _NS, (last - start_ns) / _NS)


def _iso(ns: int) -> str:
    return datetime.fromtimestamp(ns / _NS, tz=timezone.utc).isoformat(timespec='milliseconds')


def format_summary(summary: BagSummary) -> str:
    """Human-readable lines for a summary."""
    end_ns = summary.start_ns + int(summary.duration_s * _NS)
    lines = [
        f'Bag:       {summary.path}',
        f'Size:      {summary.bytes / 2**20:.1f} MiB',
        f'Start:     {_iso(summary.start_ns)} ({summary.start_ns} ns)',
        f'End:       {_iso(end_ns)}',
        f'Duration:  {summary.duration_s:.2f} s',
        f'Messages:  {summary.message_count}',
        'Topics:     (count, mean rate, first and last message in s after the start)',
    ]
    width = max((len(t.topic) for t in summary.topics), default=0)
    lines += [f'  {t.topic:<{width}}  {t.count:>7}  {t.rate_hz:>8.2f} Hz  {t.first_s:>8.2f} s  {t.last_s:>8.2f} s  '
              f'{t.msgtype}' for t in summary.topics]
    return '\n'.join(lines)
