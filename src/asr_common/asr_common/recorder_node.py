"""Episode recorder: raw subscriptions to a topic list, written as a rosbag2 MCAP folder.

Subscribes once a publisher of a listed topic appears, with QoS matched to the
publishers (a reliable topic keeps all it receives until it is written, so that a burst
faster than the writing waits instead of overwriting the oldest messages), and closes the
bag cleanly on SIGINT or SIGTERM. A publisher of another type
than the listed one on a topic is named once in an error line; its messages are not
recorded, those of the listed type are. When the disk refuses a write (full, or a file
size limit) it says so once, stops and exits 1; asr_bag_repair makes a readable bag of
what was written.
"""

from __future__ import annotations

import sys
import time
from functools import partial

from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, ReliabilityPolicy

from asr_common import node_runtime
from asr_common.bag.qos import matched_subscription_qos
from asr_common.bag.topics import EPISODE_TOPICS, TopicSpec, import_message_class, parse_topic_specs
from asr_common.bag.typestore import build_typestore
from asr_common.bag.writer import EpisodeBagWriter
from asr_common.errors import BagError
from asr_common.node_params import Param, declare

PARAMS = {
    'output': Param('bags/episode_%Y%m%d_%H%M%S', 'bag folder to create, a strftime pattern; must not exist'),
    'topics': Param(list(EPISODE_TOPICS), 'entries "<topic> <package>/msg/<Type>" to record (default: every topic '
                                          'of the node set)'),
    'extra_topics': Param([''], 'entries recorded besides topics (a launch adds its own without restating the list)'),
    'qos_depth': Param(100, 'subscription queue depth per best-effort topic (a reliable one keeps all until written)'),
    'compress': Param(True, 'zstd-compress the MCAP chunks'),
    'flush_interval': Param(1.0, 'seconds after which an open chunk is written out'),
    'discovery_period': Param(0.05, 'seconds between looks for new publishers'),
}


class EpisodeRecorder(Node):
    """Records the configured topics into one new bag folder."""

    def __init__(self) -> None:
        super().__init__('episode_recorder')
        p = declare(self, PARAMS)
        self._depth = p['qos_depth']
        specs = parse_topic_specs([e for e in [*p['topics'], *p['extra_topics']] if e.strip()])
        self._classes = {spec.msgtype: import_message_class(spec.msgtype) for spec in specs}
        typestore = build_typestore(self._classes)
        self._pending = {self.resolve_topic_name(spec.name): spec for spec in specs}
        self._writer = EpisodeBagWriter(
            time.strftime(p['output']), typestore=typestore, compress=p['compress'],
            flush_interval_s=p['flush_interval'],
        )
        self._recorded: dict[str, object] = {}
        self._recorded_types: dict[str, str] = {}
        self._warned: set[tuple[str, str]] = set()  # (topic, type) of publishers of another type, named once
        self.get_logger().info(f'Recording {len(specs)} topics into {self._writer.path}')
        self._discover()
        self._timer = self.create_timer(p['discovery_period'], self._on_timer)
        self._type_check = self.create_timer(1.0, self._check_recorded_types)

    def finished(self) -> bool:
        return bool(self._writer.failure)

    def exit_code(self) -> int:
        return 1 if self._writer.failure else 0

    def _on_timer(self) -> None:
        self._discover()
        self._guarded(self._writer.flush_if_stale)

    def _discover(self) -> None:
        for topic, spec in list(self._pending.items()):
            infos = self.get_publishers_info_by_topic(topic)
            self._name_wrong_types(topic, spec.msgtype, infos)
            right = [i for i in infos if i.topic_type == spec.msgtype]
            if right:
                self._subscribe(topic, spec, right)

    def _check_recorded_types(self) -> None:
        for topic, msgtype in self._recorded_types.items():
            self._name_wrong_types(topic, msgtype, self.get_publishers_info_by_topic(topic))

    def _name_wrong_types(self, topic: str, msgtype: str, infos: list) -> None:
        for wrong in sorted({i.topic_type for i in infos} - {msgtype}):
            if (topic, wrong) not in self._warned:
                self._warned.add((topic, wrong))
                self.get_logger().error(f"Not recording the {wrong} messages on '{topic}': the topic list says "
                                        f'{msgtype}.')

    def _subscribe(self, topic: str, spec: TopicSpec, infos: list) -> None:
        """Subscribe with the QoS matched to ``infos``, the publishers of the listed type."""
        offered = [node_runtime.to_bag_qos(i.qos_profile) for i in infos]
        qos = matched_subscription_qos(offered, depth=self._depth)
        del self._pending[topic]
        self._recorded_types[topic] = spec.msgtype
        self._writer.add_topic(topic, spec.msgtype, offered_qos=offered)
        profile = node_runtime.to_rclpy_qos(qos)
        if profile.reliability == ReliabilityPolicy.RELIABLE:  # a burst of 600 kept only its last 100 before
            profile.history = HistoryPolicy.KEEP_ALL
        self._recorded[topic] = self.create_subscription(
            self._classes[spec.msgtype], topic, partial(self._on_message, topic), profile, raw=True,
        )
        self.get_logger().info(
            f"Recording '{topic}' ({spec.msgtype}, {qos.reliability.name.lower()}, "
            f'{qos.durability.name.lower()})'
        )

    def _on_message(self, topic: str, raw: bytes) -> None:
        self._guarded(self._writer.write, topic, self.get_clock().now().nanoseconds, raw)

    def _guarded(self, write, *args) -> None:
        """Call one of the writer's methods; the first refusal of the disk is logged, and recording stops."""
        if self._writer.failure:
            return
        try:
            write(*args)
        except BagError as exc:
            self.get_logger().error(f'{exc}; recording stops.')

    def on_stop(self, executor: SingleThreadedExecutor, *, quiet_s: float = 0.2, limit_s: float = 10.0) -> None:
        """Write what the subscriptions still hold, until they stay quiet for ``quiet_s``."""
        self._timer.cancel()  # a slow discovery or chunk flush must not pass for quiet subscriptions
        self._type_check.cancel()
        deadline = time.monotonic() + limit_s
        quiet_since = time.monotonic()
        while not self._writer.failure and time.monotonic() < deadline and time.monotonic() - quiet_since < quiet_s:
            before = self._writer.message_count
            executor.spin_once(timeout_sec=0.02)
            if self._writer.message_count != before:
                quiet_since = time.monotonic()

    def close(self) -> None:
        """Close the bag and report what it holds."""
        try:
            self._writer.close()
        except BagError as exc:
            self.get_logger().error(str(exc))
            return
        self.get_logger().info(
            f'Closed {self._writer.path}: {self._writer.message_count} messages on {len(self._writer.counts)} topics'
        )
        if self._pending:
            self.get_logger().info(f"No publisher appeared on: {', '.join(sorted(self._pending))}")


def main(args: list[str] | None = None) -> int:
    return node_runtime.run_node(args, executable='episode_recorder', summary=__doc__.strip(), params=PARAMS,
                                 factory=EpisodeRecorder)


if __name__ == '__main__':
    sys.exit(main())
