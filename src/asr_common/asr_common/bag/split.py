"""Split the bag of a launch that ran many episodes (the bridge's reset_episode between them) into one bag each.

An episode's messages are those logged from its start up to the next episode's start,
where the starts are log times noted by whoever drove the episodes (asr_collect
--over-dds notes the time it asks for each reset; the previous episode is over by then,
and the next one's first frame comes after it). Two kinds of message go by what they
say instead: one that names its episode (an ``episode_id`` field: status, map update,
request, graph, record, result) goes to that episode's bag, and one logged in an
episode but stamped before that episode's first status and not before the previous
episode's (a map cloud still on its way at the reset) goes to the previous episode.
Messages are copied as recorded, bytes and log times unchanged.
"""

from __future__ import annotations

import struct
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple

from asr_common.bag.reading import open_bag
from asr_common.bag.writer import EpisodeBagWriter, check_new_bag_folder
from asr_common.errors import BagError

if TYPE_CHECKING:
    from collections.abc import Sequence

    from rosbags.highlevel import AnyReader
    from rosbags.interfaces import Connection


STATUS_TYPE = 'asr_msgs/msg/EpisodeStatus'
STAMP_TYPES = ('std_msgs/msg/Header', 'builtin_interfaces/msg/Time')  # a first field that stamps the message


class EpisodeStart(NamedTuple):
    """An episode of a long bag, from this log time (ns) on."""

    episode_id: str
    log_ns: int


def split_bag(bag: Path | str, starts: Sequence[EpisodeStart], *, folder: Path | str) -> dict[str, int]:
    """Write ``folder/<episode id>`` for each of ``starts`` (in time order); the messages each holds.

    Messages logged before the first start belong to the first episode. BagError when the
    starts are out of order or name an episode twice, or a target folder exists.
    """
    if not starts:
        raise BagError('Splitting a bag needs at least one episode start.')
    if [s.log_ns for s in starts] != sorted(s.log_ns for s in starts) or len({s.episode_id for s in starts}) < len(
            starts):
        raise BagError('The episode starts must be in time order and name each episode once.')
    targets = {s.episode_id: Path(folder) / s.episode_id for s in starts}
    for target in targets.values():
        check_new_bag_folder(target)
    with open_bag(bag) as reader:
        writers = {episode: EpisodeBagWriter(target, typestore=reader.typestore) for episode, target in targets.items()}
        try:
            _copy(reader, starts, writers)
        finally:
            for writer in writers.values():
                writer.close()
    return {episode: writer.message_count for episode, writer in writers.items()}


def _copy(reader: AnyReader, starts: Sequence[EpisodeStart], writers: dict[str, EpisodeBagWriter]) -> None:
    named = {c.id for c in reader.connections if _has_episode_id(reader, c)}
    stamped = {c.id for c in reader.connections if _first_field(reader, c) in STAMP_TYPES}
    begun = _first_stamps(reader)
    order = [s.episode_id for s in starts]
    for connection, log_ns, raw in reader.messages():
        episode = _by_time(starts, log_ns)
        if connection.id in named:
            own = reader.deserialize(raw, connection.msgtype).episode_id
            episode = own if own in writers else episode
        elif connection.id in stamped and (at := order.index(episode)) > 0:
            stamp, before = _stamp_ns(raw), order[at - 1]
            if 0 < stamp < begun.get(episode, 0) and stamp >= begun.get(before, 0):
                episode = before  # stamped in the episode before, and late
        writer = writers[episode]
        if connection.topic not in writer.counts:
            writer.add_topic(connection.topic, connection.msgtype,
                             offered_qos=getattr(connection.ext, 'offered_qos_profiles', ()))
        writer.write(connection.topic, log_ns, raw)


def _first_stamps(reader: AnyReader) -> dict[str, int]:
    """The stamp of each episode's first status (its first frame's)."""
    statuses = [c for c in reader.connections if c.msgtype == STATUS_TYPE]
    first: dict[str, int] = {}
    for connection, _, raw in reader.messages(connections=statuses) if statuses else ():
        msg = reader.deserialize(raw, connection.msgtype)
        first.setdefault(msg.episode_id, msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec)
    return first


def _stamp_ns(raw: bytes | memoryview) -> int:
    """The stamp a CDR message opens with (a Header's or a Time's), without deserialising the rest."""
    endian = '<' if raw[1] & 1 else '>'
    sec, nanosec = struct.unpack_from(f'{endian}iI', raw, 4)
    return sec * 1_000_000_000 + nanosec


def _first_field(reader: AnyReader, connection: Connection) -> str | None:
    fields = reader.typestore.fielddefs.get(connection.msgtype)
    return fields[1][0][1][1] if fields is not None and fields[1] else None


def _has_episode_id(reader: AnyReader, connection: Connection) -> bool:
    fields = reader.typestore.fielddefs.get(connection.msgtype)
    return fields is not None and any(name == 'episode_id' for name, _ in fields[1])


def _by_time(starts: Sequence[EpisodeStart], log_ns: int) -> str:
    """The episode a message logged at ``log_ns`` belongs to by time."""
    episode = starts[0].episode_id
    for start in starts[1:]:
        if log_ns < start.log_ns:
            break
        episode = start.episode_id
    return episode
