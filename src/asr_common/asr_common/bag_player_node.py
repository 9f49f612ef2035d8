"""``asr_bag_play``: republish a rosbag2 bag's raw CDR messages at their recorded pace, as ``ros2 bag play`` does.

Each topic is offered with its recorded QoS (transient local stays transient local), and
with a start offset the last messages of latched topics before it are sent first.
Services ``~/pause``, ``~/resume``, ``~/toggle_paused``, ``~/play_next`` and ``~/is_paused``
(std_srvs/srv/Trigger) steer it; ``--clock`` publishes ``/clock`` from the bag's time.
A bag that turns out damaged (it cannot be opened, a chunk cannot be read, or a whole pass
plays another number of messages than its metadata.yaml counts) ends it with one sentence.
"""

from __future__ import annotations

import sys
import threading
import time
from contextlib import ExitStack

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rosbags.interfaces import MessageDefinitionFormat
from rosgraph_msgs.msg import Clock
from std_srvs.srv import Trigger
from tqdm import tqdm

from asr_common import node_runtime
from asr_common.bag.play_options import PARAMETER_OPTIONS, PlayOptions, parse_play_options
from asr_common.bag.playback import (
    PlaybackClock,
    PlayedTopic,
    Wake,
    is_latched,
    latched_preamble,
    play_window,
    playback_qos,
    select_topics,
)
from asr_common.bag.reading import open_bag
from asr_common.bag.topics import import_message_class
from asr_common.bag.typestore import definition_mismatch
from asr_common.cli import run_command
from asr_common.errors import BagError, ConfigError

_NS = 1_000_000_000
STEP_WAIT_S = 10.0  # play_next answers once its message is out (a pass takes a step at once)


class BagPlayer(Node):
    """Publishers for a bag's selected topics, the steering services and the optional /clock."""

    def __init__(self, argv: list[str]) -> None:
        super().__init__('asr_bag_play')
        self.options = options = parse_play_options(argv, self._given_parameters())
        self._bag = ExitStack()
        self._reader = reader = self._bag.enter_context(open_bag(options.bag))
        try:  # an offset past the end or a topic the bag lacks: the bag is closed before the error goes up
            self._window = play_window(bag_start_ns=reader.start_time, bag_end_ns=reader.end_time,
                                       start_offset_s=options.start_offset_s, duration_s=options.duration_s)
            self._played = self._choose_topics()
        except Exception:
            self._bag.close()
            raise
        self._connections = [c for c in reader.connections if c.topic in self._played]
        self._topic_publishers = {
            t.bag_topic: self.create_publisher(import_message_class(t.msgtype), t.topic,
                                               node_runtime.to_rclpy_qos(t.qos))
            for t in self._played.values()
        }
        # held until playing starts (after --delay and --wait-for); ~/resume or the start lets it run
        self.clock = PlaybackClock(start_ns=self._window.start_ns, rate=options.rate, paused=True,
                                   limit_ns=self._window.stop_ns)
        self._steering = [
            self.create_service(Trigger, f'~/{name}', callback)
            for name, callback in (('pause', self._on_pause), ('resume', self._on_resume),
                                   ('toggle_paused', self._on_toggle), ('play_next', self._on_play_next),
                                   ('is_paused', self._on_is_paused))
        ]
        if options.clock_hz:
            self._clock_publisher = self.create_publisher(Clock, '/clock', 10)
            self._clock_timer = self.create_timer(1.0 / options.clock_hz, self._publish_clock)
        self.sent = 0
        self.sent_bytes = 0
        self._progress = threading.Condition()  # notified on each message sent and when a pass starts or ends
        self._passing = False
        for t in self._played.values():
            self.get_logger().info(
                f"Playing '{t.bag_topic}'" + (f" as '{t.topic}'" if t.topic != t.bag_topic else '')
                + f' ({t.msgtype}, {t.qos.reliability.name.lower()}, {t.qos.durability.name.lower()})'
            )

    def _given_parameters(self) -> dict[str, object]:
        """The options given as ROS parameters (a launch file's or -p NAME:=VALUE), by name."""
        any_type = ParameterDescriptor(dynamic_typing=True)
        given = {name: self.declare_parameter(name, None, any_type).value for name in PARAMETER_OPTIONS}
        return {name: value for name, value in given.items() if value is not None}

    def close(self) -> None:
        self._bag.close()

    def _choose_topics(self) -> dict[str, PlayedTopic]:
        by_topic = {c.topic: c for c in self._reader.connections}
        chosen = select_topics(sorted(by_topic), self.options.selection)
        if self.options.clock_hz and '/clock' in chosen:
            chosen.remove('/clock')
            self.get_logger().info("Not playing the bag's own '/clock': --clock publishes it from the bag's time.")
        chosen = [t for t in chosen if self._playable(t, by_topic[t])]
        if not chosen:
            raise BagError('No topic of the bag is left to play: none of their message types is installed.')
        return {
            topic: PlayedTopic(topic, self.options.remaps.get(topic, topic), by_topic[topic].msgtype,
                               playback_qos(by_topic[topic].ext.offered_qos_profiles, depth=self.options.qos_depth))
            for topic in chosen
        }

    def _playable(self, topic: str, connection) -> bool:
        """Whether the topic's type is installed with the definition the bag recorded (else it is left out, or,
        when asked for by name, a ConfigError)."""
        msgtype = connection.msgtype
        try:
            import_message_class(msgtype)
            recorded = connection.msgdef.data if connection.msgdef.format == MessageDefinitionFormat.MSG else ''
            changed = definition_mismatch(msgtype, recorded)
            if changed:
                raise ConfigError(f"'{topic}' was recorded with another definition of {changed} than the installed "
                                  "one, so its bytes would be misread (rosbags reads it by the bag's own definition)")
        except ConfigError as exc:
            if topic in {f"/{t.lstrip('/')}" for t in self.options.selection.topics}:
                raise
            self.get_logger().warning(f"Not playing '{topic}': {exc}")
            return False
        return True

    def _publish_clock(self) -> None:
        sec, nanosec = divmod(self.clock.bag_ns(), _NS)
        message = Clock()
        message.clock.sec, message.clock.nanosec = sec, nanosec
        self._clock_publisher.publish(message)

    def _answer(self, response: Trigger.Response, *, success: bool, message: str) -> Trigger.Response:
        response.success, response.message = success, message
        return response

    def _on_pause(self, _request, response):
        self.clock.pause()
        return self._answer(response, success=True, message='paused')

    def _on_resume(self, _request, response):
        self.clock.resume()
        return self._answer(response, success=True, message='playing')

    def _on_toggle(self, _request, response):
        (self.clock.resume if self.clock.paused else self.clock.pause)()
        return self._answer(response, success=True, message='paused' if self.clock.paused else 'playing')

    def _on_play_next(self, _request, response):
        with self._progress:
            before, passing = self.sent, self._passing
            if not self.clock.step():
                return self._answer(response, success=False, message='play_next works only while paused')
            if not passing:  # before playing starts: the first message goes then
                return self._answer(response, success=True, message='the next message goes once playing starts')
            # answered once the message is out, so that a resume or pause right after it finds no step pending
            # (answered earlier, "play_next, resume, pause" would sometimes send nothing)
            sent = self._progress.wait_for(lambda: self.sent > before or not self._passing, timeout=STEP_WAIT_S)
        if not sent or self.sent == before:
            return self._answer(response, success=False, message='no message is left to play')
        return self._answer(response, success=True, message='next message sent')

    def _on_is_paused(self, _request, response):
        return self._answer(response, success=self.clock.paused, message='paused' if self.clock.paused else 'playing')

    def wait_for_subscribers(self, stop: threading.Event) -> bool:
        """Block until every ``--wait-for`` topic has its subscribers; False when stopped first."""
        for topic, count in self.options.wait_for:
            if self.count_subscribers(topic) < count:
                self.get_logger().info(f"Waiting for {count} subscriber(s) of '{topic}'")
            while not stop.is_set() and self.count_subscribers(topic) < count:
                stop.wait(0.05)
        return not stop.is_set()

    def play(self) -> bool:
        """Play the window once (or until stopped, with --loop); False when stopped early."""
        if not self.options.start_paused:
            self.clock.resume()
        while True:
            if not self._play_pass():
                return False
            if not self.options.loop:
                return True

    def _play_pass(self) -> bool:
        self.clock.jump(self._window.start_ns)
        self._send_latched_preamble()
        span_s = (self._window.stop_ns - self._window.start_ns) / _NS
        hide = None if self.options.progress is None else not self.options.progress  # None: when not a terminal
        played = 0
        with tqdm(total=round(span_s, 2), unit='s', desc='bag time', disable=hide, leave=False) as bar:
            shown = self._window.start_ns
            self._set_passing(True)
            try:
                for connection, stamp, raw in self._window_messages():
                    if self.clock.wait_until(stamp) is Wake.STOPPED:
                        return False
                    self._topic_publishers[connection.topic].publish(raw)
                    played += 1
                    self._count_sent(len(raw))
                    bar.update(round((stamp - shown) / _NS, 2))
                    shown = stamp
            finally:
                self._set_passing(False)
        self._check_all_played(played)
        return True

    def _set_passing(self, passing: bool) -> None:
        with self._progress:
            self._passing = passing
            self._progress.notify_all()

    def _count_sent(self, size: int) -> None:
        with self._progress:
            self.sent += 1
            self.sent_bytes += size
            self._progress.notify_all()

    def _window_messages(self):
        """The window's messages in time order; BagError when a chunk of the bag cannot be read."""
        messages = self._reader.messages(connections=self._connections, start=self._window.start_ns,
                                         stop=self._window.stop_ns + 1)
        while True:
            try:
                message = next(messages)
            except StopIteration:
                return
            except Exception as exc:  # rosbags' ReaderError, zstd's and lz4's errors, struct.error alike
                raise BagError(f"'{self.options.bag}' is damaged: reading its messages failed after {self.sent} were "
                               f'played ({type(exc).__name__}: {exc}).') from None
            yield message

    def _check_all_played(self, played: int) -> None:
        """A pass over the whole bag plays the messages its metadata.yaml counts (rosbags skips those it cannot
        place in the bag's time span or index, silently)."""
        if self.options.start_offset_s > 0 or self.options.duration_s is not None:
            return
        counted = sum(c.msgcount for c in self._connections)
        if played != counted:
            raise BagError(f"'{self.options.bag}' is damaged: it played {played} of the {counted} messages its "
                           'metadata.yaml counts on the topics played.')

    def _send_latched_preamble(self) -> None:
        if self._window.start_ns <= self._reader.start_time:
            return
        latched = [c for c in self._connections if is_latched(self._played[c.topic].qos)]
        if not latched:
            return
        before = ((c.topic, stamp, raw) for c, stamp, raw in
                  self._reader.messages(connections=latched, stop=self._window.start_ns))
        preamble = latched_preamble(before, depth=self.options.qos_depth)
        for topic, _, raw in preamble:
            self._topic_publishers[topic].publish(raw)
        self.sent += len(preamble)
        self.get_logger().info(f'Sent {len(preamble)} latched messages recorded before the start offset first')

    def flush(self) -> bool:
        """Wait until reliable subscribers have acknowledged everything sent."""
        return node_runtime.flush(self._topic_publishers.values())


def _play(argv: list[str], ros_args: list[str]) -> None:
    stop = node_runtime.init(['asr_bag_play', *ros_args])
    player = None
    try:
        player = BagPlayer(argv)
        executor = SingleThreadedExecutor()
        executor.add_node(player)
        spinner = threading.Thread(target=executor.spin, daemon=True)
        spinner.start()
        threading.Thread(target=lambda: (stop.wait(), player.clock.stop()), daemon=True).start()
        try:
            _play_and_report(player, player.options, stop)
        finally:
            executor.shutdown()
            spinner.join()
    finally:
        if player is not None:
            player.close()
        node_runtime.destroy(player)


def _play_and_report(player: BagPlayer, options: PlayOptions, stop: threading.Event) -> None:
    logger = player.get_logger()
    if options.delay_s > 0:
        stop.wait(options.delay_s)
    if not player.wait_for_subscribers(stop):
        return
    started = time.monotonic()
    finished = player.play()
    elapsed = max(time.monotonic() - started, 1e-9)
    acked = player.flush()
    logger.info(
        f"{'Played' if finished else 'Stopped after'} {player.sent} messages, {player.sent_bytes / 1e6:.1f} MB "
        f'in {elapsed:.2f} s ({player.sent / elapsed:.1f} messages/s, {player.sent_bytes / 1e6 / elapsed:.1f} MB/s)'
        + ('' if acked else '; not every reliable subscriber acknowledged the last messages')
    )


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    ros_args = argv[argv.index('--ros-args'):] if '--ros-args' in argv else []
    own = argv[: len(argv) - len(ros_args)]  # parsed with the node's parameters: argparse exits 2 on a bad one
    return run_command('asr_bag_play', lambda: _play(own, ros_args))


if __name__ == '__main__':
    sys.exit(main())
