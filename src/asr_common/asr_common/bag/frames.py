"""A recorded episode's RGB-D frames, paired from its bag as the mapping node pairs them live.

Colour, depth, camera info and camera pose go through the same ``FrameAssembler``: one
rectified, checked frame per colour image, or the reason it was dropped. A bag is read at
once, so every part may wait until the end; what is still incomplete then is dropped.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import ExitStack
from pathlib import Path
from typing import NamedTuple

from rosbags.highlevel import AnyReader
from rosbags.highlevel.anyreader import AnyReaderError

from asr_common import names
from asr_common.bag.reading import open_bag
from asr_common.errors import BagError
from asr_common.rgbd_frames import Frame, FrameAssembler, FrameError, part_value

_END_NS = 10**15  # arrival time after which a bag's incomplete frames are dropped


class FrameTopics(NamedTuple):
    """The bag's topics of what a frame is made of (the recorder's names by default)."""

    colour: str = '/' + names.COLOUR
    depth: str = '/' + names.DEPTH
    info: str = '/' + names.COLOUR_INFO
    pose: str = '/' + names.CAMERA_POSE


class RecordedFrames(NamedTuple):
    """The frames a bag holds, and why the others were dropped."""

    frames: list[Frame]
    dropped: list[str]


def check_topics(bag: Path | str, present: set[str], topics: FrameTopics) -> None:
    """BagError naming the frame topics ``bag`` lacks, if any."""
    missing = [topic for topic in topics if topic not in present]
    if missing:
        raise BagError(f"Bag '{bag}' has no {', '.join(missing)} topic, which a frame needs.")


def bag_frames(bag: Path | str, *, topics: FrameTopics = FrameTopics(), max_pose_age: float = 0.05,
               sync_slop: float = 0.01) -> Iterator[Frame | FrameError]:
    """The frames of ``bag`` in the order they are decided, or the reasons some were dropped. Raises BagError at
    once (before the first frame is asked for) if the bag cannot be opened or lacks a topic."""
    with ExitStack() as stack:
        reader = stack.enter_context(open_bag(bag))
        check_topics(bag, {c.topic for c in reader.connections}, topics)
        assembler = FrameAssembler(max_pose_age_ns=int(max_pose_age * 1e9), slop_ns=int(sync_slop * 1e9),
                                   hold_ns=_END_NS)
        return _decided(reader, stack.pop_all(), assembler, bag=bag, topics=topics)


def _decided(reader: AnyReader, owner: ExitStack, assembler: FrameAssembler, *, bag: Path | str,
             topics: FrameTopics) -> Iterator[Frame | FrameError]:
    """What ``assembler`` decides of the bag's frame messages; ``owner`` closes the reader at the end."""
    kinds = {topic: kind for kind, topic in zip(topics._fields, topics)}
    with owner:
        try:
            for connection, _, raw in reader.messages(connections=[c for c in reader.connections if c.topic in kinds]):
                msg = reader.deserialize(raw, connection.msgtype)
                stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
                try:
                    value = part_value(kinds[connection.topic], msg)
                except ValueError as exc:
                    yield FrameError(f'a {kinds[connection.topic]} message at {stamp} ns is unusable ({exc})')
                    continue
                yield from assembler.add(kinds[connection.topic], stamp, value, now_ns=0)
        except (AnyReaderError, OSError) as exc:
            raise BagError(f"Cannot read bag '{bag}': {exc}.") from None
        yield from assembler.expire(now_ns=2 * _END_NS)


def read_frames(bag: Path | str, *, topics: FrameTopics = FrameTopics(), max_pose_age: float = 0.05,
                sync_slop: float = 0.01) -> RecordedFrames:
    """Every frame of ``bag`` in stamp order, and the reasons for those dropped; BagError as ``bag_frames``."""
    frames, dropped = [], []
    for result in bag_frames(bag, topics=topics, max_pose_age=max_pose_age, sync_slop=sync_slop):
        (dropped.append(str(result)) if isinstance(result, FrameError) else frames.append(result))
    frames.sort(key=lambda f: f.stamp_ns)
    return RecordedFrames(frames, dropped)
