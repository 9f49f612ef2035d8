"""The headless runner's bag: the recorder's topic list and layout, written from messages in one process."""

from __future__ import annotations

from pathlib import Path
from typing import Protocol

from rclpy.serialization import serialize_message

from asr_common import node_runtime
from asr_common.bag.topics import EPISODE_TOPICS, TopicSpec, import_message_class, parse_topic_specs
from asr_common.bag.typestore import build_typestore
from asr_common.bag.writer import EpisodeBagWriter

MAP_TOPICS = ('occupancy', 'free_space', 'frontiers', 'rois', 'gaussians', 'map_updated',
              'graph_markers')  # latched with depth 1 by their nodes, as the bag's QoS metadata says


class Sink(Protocol):
    def write(self, topic: str, stamp_ns: int, msg: object) -> None: ...


class NoBag:
    """A sink that keeps nothing (evaluation runs that need only the summary)."""

    def write(self, topic: str, stamp_ns: int, msg: object) -> None:
        pass

    def close(self) -> None:
        pass


class EpisodeBag:
    """Writes the recorder's topics (absolute names) to a new bag; other topics are not recorded."""

    def __init__(self, path: Path, *, topics: list[TopicSpec] | None = None, compress: bool = True) -> None:
        specs = topics or parse_topic_specs(list(EPISODE_TOPICS))
        self._types = {('/' + s.name.lstrip('/')): s.msgtype for s in specs}
        typestore = build_typestore({s.msgtype: import_message_class(s.msgtype) for s in specs})
        self._writer = EpisodeBagWriter(path, typestore=typestore, compress=compress)
        self.path = self._writer.path

    def write(self, topic: str, stamp_ns: int, msg: object) -> None:
        name = '/' + topic.lstrip('/')
        if name not in self._types:
            return
        if name not in self._writer.counts:
            depth = 1 if name.lstrip('/') in MAP_TOPICS else 100
            qos = node_runtime.to_bag_qos(node_runtime.reliable_latched(depth))
            self._writer.add_topic(name, self._types[name], offered_qos=[qos])
        self._writer.write(name, stamp_ns, serialize_message(msg))

    @property
    def counts(self) -> dict[str, int]:
        return dict(self._writer.counts)

    def close(self) -> None:
        self._writer.close()
