"""Open a recorded bag for reading, with one clear sentence when it cannot be read."""

from __future__ import annotations

from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

from rosbags.highlevel import AnyReader
from rosbags.highlevel.anyreader import AnyReaderError

from asr_common.errors import BagError

if TYPE_CHECKING:
    from collections.abc import Iterator


@contextmanager
def open_bag(path: Path | str) -> Iterator[AnyReader]:
    """An open AnyReader on a rosbag2 folder (MCAP or SQLite 3); BagError when it is not one."""
    path = Path(path)
    if not path.exists():
        raise BagError(f"Bag '{path}' does not exist.")
    if path.is_dir() and not (path / 'metadata.yaml').is_file():
        raise BagError(f"'{path}' holds no metadata.yaml, so it is no rosbag2 bag (asr_bag_repair mends one left by a "
                       'killed recorder).')
    try:
        reader = AnyReader([path])
        reader.open()
    except (AnyReaderError, OSError) as exc:
        raise BagError(f"'{path}' is not a readable rosbag2 bag: {exc}") from None
    except Exception as exc:  # rosbags' parsers raise TypeError, KeyError, UnicodeDecodeError on damaged files
        raise BagError(f"'{path}' is not a readable rosbag2 bag: {type(exc).__name__}: {exc}.") from None
    if not reader.is2:
        reader.close()
        raise BagError(f"'{path}' is a ROS 1 bag; only rosbag2 bags (MCAP or SQLite 3 folders) are read.")
    try:
        yield reader
    finally:
        reader.close()


def read_topic(path: Path | str, topic: str) -> list:
    """Every message of ``topic`` in the bag at ``path``, deserialised, in log order; BagError as open_bag."""
    with open_bag(path) as reader:
        wanted = [c for c in reader.connections if c.topic == topic]
        if not wanted:  # no connections would mean all of them to rosbags
            return []
        return [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(connections=wanted)]
