"""The headless runner's bag: the recorder's topic list and layout, written from messages in one process."""

from __future__ import annotations

from pathlib import Path
from typing import Protocol

import yaml
from rclpy.serialization import serialize_message

from asr_common import node_runtime
from asr_common.bag.topics import TopicSpec, import_message_class, parse_topic_specs
from asr_common.bag.typestore import build_typestore
from asr_common.bag.writer import EpisodeBagWriter
from asr_common.errors import ConfigError
from asr_common.launch_description import package_share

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


def recorder_topics(path: Path | None = None) -> list[TopicSpec]:
    """The topic list of the recorder's YAML (by default the installed config/recorder.yaml)."""
    path = path or package_share('asr_common') / 'config' / 'recorder.yaml'
    try:
        document = yaml.safe_load(path.read_text(encoding='utf-8'))
        entries = document['episode_recorder']['ros__parameters']['topics']
    except (OSError, yaml.YAMLError, KeyError, TypeError) as exc:
        raise ConfigError(f"Cannot read the recorder's topic list from '{path}': {exc}") from None
    return parse_topic_specs([e for e in entries if e.strip()])


class EpisodeBag:
    """Writes the recorder's topics (absolute names) to a new bag; other topics are not recorded."""

    def __init__(self, path: Path, *, topics: list[TopicSpec] | None = None, compress: bool = True) -> None:
        specs = topics or recorder_topics()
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
