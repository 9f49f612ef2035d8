"""Repair a bag whose recorder died without closing it (SIGKILL, power loss).

Such a bag has no metadata.yaml and its .mcap has no summary; its complete
chunks are intact. The repair reads the records in order up to the first damaged
one, writes them as a new, closed bag in place, and keeps the original file
beside it as ``<name>.mcap.damaged`` so that nothing is lost.
"""

from __future__ import annotations

import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import BinaryIO, NamedTuple

from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader
from rosbags.rosbag2.metadata import parse_qos
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from asr_common.bag.writer import EpisodeBagWriter
from asr_common.errors import BagError

DAMAGED_SUFFIX = '.damaged'


class RepairReport(NamedTuple):
    """What a repair recovered."""

    messages: int
    counts: dict[str, int]
    damaged_file: Path
    complete: bool  # the source ended cleanly (no damaged record)


def is_intact(bag: Path) -> bool:
    """True when the bag has metadata.yaml and an .mcap with a readable summary."""
    mcaps = list(bag.glob('*.mcap'))
    if not (bag / 'metadata.yaml').is_file() or len(mcaps) != 1:
        return False
    try:
        with mcaps[0].open('rb') as stream:
            return make_reader(stream).get_summary() is not None
    except (McapError, OSError, ValueError, EOFError):
        return False


def _single_mcap(bag: Path) -> Path:
    if not bag.is_dir():
        raise BagError(f"'{bag}' is not a bag folder.")
    mcaps = sorted(bag.glob('*.mcap'))
    if len(mcaps) != 1:
        raise BagError(f"Bag folder '{bag}' holds {len(mcaps)} .mcap files; a repair needs exactly one.")
    return mcaps[0]


def repair_bag(bag: Path | str) -> RepairReport:
    """Rewrite ``bag`` from the readable records of its .mcap; raise BagError if impossible."""
    bag = Path(bag)
    source = _single_mcap(bag)
    if is_intact(bag):
        raise BagError(f"Bag '{bag}' is intact; there is nothing to repair.")
    damaged = source.with_name(source.name + DAMAGED_SUFFIX)
    if damaged.exists():
        raise BagError(f"'{damaged}' exists already; move it away before repairing again.")
    workdir = bag.parent / f'.{bag.name}.repair'
    if workdir.exists():
        shutil.rmtree(workdir)
    workdir.mkdir()
    try:
        report = _rewrite(source, workdir / bag.name, damaged)
        source.rename(damaged)
        (bag / 'metadata.yaml').unlink(missing_ok=True)
        for item in (workdir / bag.name).iterdir():
            item.rename(bag / item.name)
    finally:
        shutil.rmtree(workdir, ignore_errors=True)
    return report


class _ReadableRecords:
    """The schema, channel and message records of an .mcap, in file order, up to its first unreadable one."""

    def __init__(self, stream: BinaryIO) -> None:
        self._stream = stream
        self.complete = False  # the file ended cleanly, with no damaged or half-written record

    def __iter__(self) -> Iterator[Schema | Channel | Message]:
        records = StreamReader(self._stream, record_size_limit=2**31).records
        while True:
            try:
                record = next(records)
            except StopIteration:
                self.complete = True
                return
            except (McapError, EOFError, ValueError, OSError):
                return  # the damaged (or still unwritten) tail starts here
            if isinstance(record, (Schema, Channel, Message)):
                yield record


def count_written(bag: Path | str) -> dict[str, int]:
    """Messages per topic that a bag's .mcap holds on disk now, closed or still being recorded."""
    channels: dict[int, str] = {}
    counts: dict[str, int] = {}
    with _single_mcap(Path(bag)).open('rb') as stream:
        for record in _ReadableRecords(stream):
            if isinstance(record, Channel):
                channels[record.id] = record.topic
            elif isinstance(record, Message) and record.channel_id in channels:
                topic = channels[record.channel_id]
                counts[topic] = counts.get(topic, 0) + 1
    return counts


def _rewrite(source: Path, target: Path, damaged: Path) -> RepairReport:
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    store = get_typestore(Stores.ROS2_JAZZY)
    writer = EpisodeBagWriter(target, typestore=store)
    messages = 0
    with source.open('rb') as stream:
        readable = _ReadableRecords(stream)
        for record in readable:
            if isinstance(record, Schema):
                schemas[record.id] = record
                store.register(get_types_from_msg(record.data.decode(), record.name))
            elif isinstance(record, Channel):
                channels[record.id] = record
                qos = parse_qos(record.metadata.get('offered_qos_profiles', '[]'))
                if record.topic not in writer.counts:
                    writer.add_topic(record.topic, schemas[record.schema_id].name, offered_qos=qos)
            elif record.channel_id in channels:
                writer.write(channels[record.channel_id].topic, record.log_time, record.data)
                messages += 1
    writer.close()
    return RepairReport(messages, dict(writer.counts), damaged, readable.complete)
