"""Write an episode as a rosbag2 folder: metadata.yaml + one zstd-chunked .mcap.

Completed chunks go to the operating system as soon as they close, and a chunk
is closed once it holds 1 MiB or is older than ``flush_interval_s``; a writer
killed with SIGKILL therefore loses at most its last chunk (see ``repair``). A write
the file system refuses (a full disk, a file size limit) is a BagError that says how
many messages the bag holds, and the writer takes nothing more.
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import TYPE_CHECKING

from rosbags.rosbag2 import Writer, WriterError
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode, StoragePlugin

from asr_common.errors import BagError

if TYPE_CHECKING:
    from collections.abc import Sequence

    from rosbags.interfaces import Connection, Qos
    from rosbags.typesys.store import Typestore

BAG_VERSION = 9


def check_new_bag_folder(path: Path) -> None:
    """Raise BagError unless ``path`` can become a new bag folder; touch nothing."""
    if path.exists():
        raise BagError(f"Bag folder '{path}' already exists; choose another output or remove it.")
    parent = path.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise BagError(f"Cannot create bag folder '{path}': '{parent}' is not a writable folder.")


class EpisodeBagWriter:
    """A rosbag2 MCAP writer with per-topic message counts and timed chunk flushes."""

    def __init__(
        self,
        path: Path | str,
        *,
        typestore: Typestore,
        compress: bool = True,
        flush_interval_s: float = 1.0,
    ) -> None:
        self.path = Path(path)
        check_new_bag_folder(self.path)
        self._typestore = typestore
        self._flush_interval_s = flush_interval_s
        self._writer = Writer(self.path, version=BAG_VERSION, storage_plugin=StoragePlugin.MCAP)
        if compress:
            self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        self._connections: dict[str, Connection] = {}
        self.counts: dict[str, int] = {}
        self.bytes_written = 0
        self.failure = ''  # why the file system refused a write; the writer takes nothing after it
        self._chunk_opened_at: float | None = None
        try:
            self._writer.open()
        except (OSError, WriterError) as exc:
            raise BagError(f"Cannot create bag folder '{self.path}': {exc}") from None

    @property
    def message_count(self) -> int:
        """Messages written so far, over all topics."""
        return sum(self.counts.values())

    def add_topic(self, topic: str, msgtype: str, *, offered_qos: Sequence[Qos] = ()) -> None:
        """Register a topic; its definition is embedded from the type store."""
        if topic in self._connections:
            raise BagError(f"Topic '{topic}' is already in the bag.")
        self._connections[topic] = self._writer.add_connection(
            topic, msgtype, typestore=self._typestore, offered_qos_profiles=list(offered_qos)
        )
        self.counts[topic] = 0

    def write(self, topic: str, timestamp_ns: int, raw: bytes | memoryview) -> None:
        """Append one CDR-serialised message received at ``timestamp_ns``; BagError once the disk refuses."""
        if self.failure:
            raise BagError(self.failure)
        try:
            self._writer.write(self._connections[topic], timestamp_ns, raw)
            if self._storage_chunk_size() == 0:  # the storage just closed a full chunk
                self._after_chunk_closed()
        except OSError as exc:
            raise self._refused(exc) from None
        self.counts[topic] += 1
        self.bytes_written += len(raw)
        if self._chunk_opened_at is None:
            self._chunk_opened_at = time.monotonic()

    def flush_if_stale(self) -> None:
        """Close the pending chunk if it is older than the flush interval."""
        if self._chunk_opened_at is None or self.failure:
            return
        if time.monotonic() - self._chunk_opened_at >= self._flush_interval_s:
            storage = self._writer.storage
            try:
                if storage is not None and self._storage_chunk_size() > 0:
                    storage.close_chunk()
                self._after_chunk_closed()
            except OSError as exc:
                raise self._refused(exc) from None

    def _refused(self, exc: OSError) -> BagError:
        """The BagError of a write the file system refused; the writer takes nothing after it."""
        self.failure = (f"Cannot write to bag '{self.path}' ({exc.strerror}); it holds the {self.message_count} "
                        'messages before')
        return BagError(self.failure)

    def close(self) -> None:
        """Write the summary and metadata.yaml; the bag is complete afterwards.

        BagError when the file system refuses: the complete chunks stay on disk, and
        ``asr_bag_repair`` makes a readable bag of them.
        """
        if self._writer.storage is None:
            return
        try:
            self._writer.close()
        except (OSError, WriterError) as exc:
            reason = getattr(exc, 'strerror', None) or str(exc)
            raise BagError(f"Cannot finish bag '{self.path}' ({reason}); asr_bag_repair {self.path} recovers the "
                           'messages of its complete chunks') from None

    def _storage_chunk_size(self) -> int:
        storage = self._writer.storage
        return storage.chunk.bio.tell() if storage is not None else 0

    def _after_chunk_closed(self) -> None:
        storage = self._writer.storage
        if storage is not None:
            storage.bio.flush()
        self._chunk_opened_at = None
