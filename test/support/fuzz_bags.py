"""Small MCAP bags for the player's fuzz tests, written as the recorder writes them (zstd chunks)."""

from __future__ import annotations

from pathlib import Path

from rclpy.serialization import serialize_message
from std_msgs.msg import String

from asr_common.bag.typestore import build_typestore
from asr_common.bag.writer import EpisodeBagWriter


def string_bag(path: Path, topics: list[str], *, count: int, step_ns: int, per_chunk: int = 5) -> Path:
    """A bag of ``count`` std_msgs/String per topic, ``step_ns`` apart from 1 s on, ``per_chunk`` to a chunk."""
    writer = EpisodeBagWriter(path, typestore=build_typestore(['std_msgs/msg/String']), flush_interval_s=0.0)
    for topic in topics:
        writer.add_topic(topic, 'std_msgs/msg/String')
    for k in range(count):
        for offset, topic in enumerate(topics):
            writer.write(topic, 10**9 + k * step_ns + offset, serialize_message(String(data=f'{topic} {k} ' * k)))
        if k % per_chunk == per_chunk - 1:
            writer.flush_if_stale()  # a flush interval of 0: the chunk closes now
    writer.close()
    return path
