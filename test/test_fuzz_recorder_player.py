"""The episode recorder under fuzzed messages over real DDS: whatever the content (NaN and infinite floats,
empty and 8 MB arrays, strings of any Unicode, bursts), every message of a configured type is in the bag,
byte for byte; a publisher of another type on a recorded topic is logged and its messages are not recorded,
before or after the right one appears; and the recorder closes a bag that rosbags reads.

The messages come from hypothesis (derandomized). The bag is checked once, after SIGINT, against
the CDR bytes of everything sent. asr_bag_play's fuzz is test_fuzz_bag_player.py.
"""

from __future__ import annotations

import array
import struct
import sys
from contextlib import contextmanager
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import PoseStamped
from hypothesis import Phase, given, settings
from hypothesis import strategies as st
from rclpy.duration import Duration
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.highlevel import AnyReader
from sensor_msgs.msg import Image
from std_msgs.msg import Float64MultiArray, Header, Int32, MultiArrayDimension, String

sys.path.insert(0, str(Path(__file__).resolve().parent / 'support'))
from fuzz_waits import FuzzCounts, fuzz_counts, lines, print_counts, wait_for  # noqa: E402
from graph_fuzz import FUZZ, STATUS_STAMPS  # noqa: E402
from node_under_test import NodeFixture, Turns, node_and_driver  # noqa: E402
from processes import Running, recorder_argv, stop  # noqa: E402
from ros_watch import Watcher  # noqa: E402

TOPICS = {'/fz_pose': PoseStamped, '/fz_text': String, '/fz_image': Image, '/fz_array': Float64MultiArray,
          '/fz_burst': Header}
EARLY_WRONG = '/fz_early_wrong'  # its first publisher has another type than the topic list's String
WRONG_TYPES = {'std_msgs/msg/Int32': Int32, 'sensor_msgs/msg/Image': Image, 'std_msgs/msg/Header': Header}
RELIABLE = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
NO_SHRINK = (Phase.explicit, Phase.generate)  # the bag keeps what a failing example sent: shrinking would mislead
TEXT = st.text(max_size=300)  # any Unicode but surrogates (which UTF-8 cannot carry)


def type_name(cls: type) -> str:
    return f"{cls.__module__.split('.')[0]}/msg/{cls.__name__}"


class RecorderDriver(Watcher):
    """Publishers of the recorded topics; keeps the CDR bytes of what it sent per topic, and counts it."""

    def __init__(self, counts: FuzzCounts) -> None:
        super().__init__('recorder_fuzz')
        self.publishers = {topic: self.node.create_publisher(cls, topic, RELIABLE) for topic, cls in TOPICS.items()}
        self.sent: dict[str, list[bytes]] = {topic: [] for topic in [*TOPICS, EARLY_WRONG]}
        self.counts = counts

    def send(self, topic: str, msg, publisher=None) -> None:
        (publisher or self.publishers[topic]).publish(msg)
        self.sent[topic].append(serialize_message(msg))
        self.counts['tried'] += 1

    def acked(self, running, topic: str, publisher=None) -> None:
        """Wait until the recorder's subscription has acknowledged everything sent on ``topic``."""
        if not (publisher or self.publishers[topic]).wait_for_all_acked(Duration(seconds=60)):
            self.counts['hangs'] += 1
            raise AssertionError(f"the recorder did not acknowledge the messages on '{topic}' within 60 s:\n"
                                 f'{running.output()[-3000:]}')
        assert running.process.poll() is None, running.output()[-3000:]


class Recorder(NamedTuple):
    """A running episode recorder, the driver that publishes to it, the bag it writes, and what the tests counted:
    the messages sent, recorded and rejected, the examples of each fuzz (fuzzed messages, bursts, publishers of
    another type), hangs."""

    node: Running
    driver: RecorderDriver
    bag: Path
    counts: FuzzCounts


@contextmanager
def recording(folder: Path):
    """A recorder of the fuzzed topics into a bag in ``folder``."""
    topics = [f'{t} {type_name(c)}' for t, c in TOPICS.items()] + [f'{EARLY_WRONG} std_msgs/msg/String']
    counts = fuzz_counts('tried', 'fuzzed', 'bursts', 'other_types', 'recorded', 'rejected')
    with node_and_driver(recorder_argv(output=folder / 'bag', topics=topics), log=folder / 'recorder.log',
                         ready='Recording 6 topics', driver=lambda: RecorderDriver(counts),
                         connected=lambda d: all(p.get_subscription_count() for p in d.publishers.values())
                         ) as (node, driver):
        yield Recorder(node, driver, folder / 'bag', counts)
        print_counts('episode_recorder', counts)


@pytest.fixture(scope='module')
def recorder(tmp_path_factory) -> NodeFixture[Recorder]:
    """The recorder of every test; a fresh one once a test has stopped it."""
    with Turns() as turns:
        yield NodeFixture(lambda: recording(tmp_path_factory.mktemp('fuzz')), turns)


@st.composite
def fuzzed_message(draw) -> tuple[str, object]:
    """One message for a recorded topic with fuzzed content."""
    topic = draw(st.sampled_from(['/fz_pose', '/fz_text', '/fz_image', '/fz_array']))
    stamp = {'sec': draw(STATUS_STAMPS['sec']), 'nanosec': draw(STATUS_STAMPS['nanosec'])}
    header = Header(frame_id=draw(TEXT))
    header.stamp.sec, header.stamp.nanosec = stamp['sec'], stamp['nanosec']
    if topic == '/fz_pose':
        msg = PoseStamped(header=header)
        p, q = msg.pose.position, msg.pose.orientation
        p.x, p.y, p.z, q.x, q.y, q.z, q.w = draw(st.lists(st.floats(), min_size=7, max_size=7))
    elif topic == '/fz_text':
        msg = String(data=draw(st.one_of(TEXT, st.sampled_from(['', '\x00', 'é' * 100_000, 'x' * 1_000_000]))))
    elif topic == '/fz_image':
        size = draw(st.sampled_from([0, 1, 1000, 8 * 2**20]))
        data = np.random.default_rng(draw(st.integers(0, 2**16))).integers(0, 256, size, dtype=np.uint8)
        msg = Image(header=header, height=draw(st.integers(0, 2**32 - 1)), width=draw(st.integers(0, 2**32 - 1)),
                    encoding=draw(TEXT), is_bigendian=draw(st.integers(0, 255)), step=draw(st.integers(0, 2**32 - 1)),
                    data=data.tobytes())
    else:
        size = draw(st.sampled_from([0, 1, 7, 1_000_000]))
        values = np.random.default_rng(draw(st.integers(0, 2**16))).normal(0, 1e300, size)
        values[::3] = draw(st.sampled_from([np.nan, np.inf, -np.inf, 0.0, -0.0, 5e-324]))
        msg = Float64MultiArray(data=array.array('d', values.tobytes()))
        msg.layout.dim = [MultiArrayDimension(label=draw(TEXT), size=size, stride=draw(st.integers(0, 2**32 - 1)))]
        msg.layout.data_offset = draw(st.integers(0, 2**32 - 1))
    return topic, msg


@pytest.mark.fuzz
@settings(FUZZ, max_examples=40, phases=NO_SHRINK)
@given(sent=fuzzed_message())
def test_a_message_of_any_content_is_recorded(recorder, sent) -> None:
    node, driver, _, counts = recorder.running()
    topic, msg = sent
    counts['fuzzed'] += 1
    driver.send(topic, msg)
    assert node.process.poll() is None, node.output()[-3000:]


@pytest.mark.fuzz
@settings(FUZZ, max_examples=4, phases=NO_SHRINK)
@given(size=st.integers(50, 600), frame_ids=st.lists(TEXT, min_size=1, max_size=5))
def test_a_burst_is_recorded_whole(recorder, size: int, frame_ids: list[str]) -> None:
    node, driver, _, counts = recorder.running()
    counts['bursts'] += 1
    for k in range(size):
        header = Header(frame_id=frame_ids[k % len(frame_ids)])
        header.stamp.sec = k
        driver.send('/fz_burst', header)
    assert node.process.poll() is None, node.output()[-3000:]


def wrong_type_publisher(topic: str, cls: type):
    """A publisher of ``cls`` on ``topic`` in a participant of its own (one participant holds one type a topic)."""
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('recorder_fuzz_wrong_type', context=context)
    return context, node, node.create_publisher(cls, topic, RELIABLE)


def close(context, node) -> None:
    node.destroy_node()
    rclpy.try_shutdown(context=context)


@pytest.mark.fuzz
@settings(FUZZ, max_examples=4, phases=NO_SHRINK)
@given(topic=st.sampled_from(['/fz_pose', '/fz_text', '/fz_array']), wrong=st.sampled_from(sorted(WRONG_TYPES)),
       count=st.integers(1, 20))
def test_a_publisher_of_another_type_on_a_recorded_topic_is_logged(recorder, topic: str, wrong: str,
                                                                  count: int) -> None:
    node, driver, _, counts = recorder.running()
    counts['other_types'] += 1
    context, other, publisher = wrong_type_publisher(topic, WRONG_TYPES[wrong])
    try:
        warned = f"Not recording the {wrong} messages on '{topic}'"
        wait_for(driver, node, counts, lines(node, warned, 1), f'the error line on the {wrong} publisher of {topic}')
        for _ in range(count):
            publisher.publish(WRONG_TYPES[wrong]())
            counts['rejected'] += 1
        for k in range(count):  # the right type still goes into the bag beside it
            driver.send(topic, TOPICS[topic](header=Header(frame_id=f'beside {wrong} {k}'))
                        if topic == '/fz_pose' else TOPICS[topic]())
    finally:
        close(context, other)
    assert node.output().count(warned) == 1  # once for each topic and type


@pytest.mark.fuzz
def test_a_topic_whose_first_publisher_has_another_type_is_recorded_from_the_right_one(recorder) -> None:
    node, driver, _, counts = recorder.running()
    context, other, wrong = wrong_type_publisher(EARLY_WRONG, Int32)
    try:
        wait_for(driver, node, counts, lines(node, f"Not recording the std_msgs/msg/Int32 messages on '{EARLY_WRONG}'",
                                             1), f'the error line on the Int32 publisher of {EARLY_WRONG}')
        wrong.publish(Int32(data=1))
        counts['rejected'] += 1
        right = driver.node.create_publisher(String, EARLY_WRONG, RELIABLE)
        wait_for(driver, node, counts, lines(node, f"Recording '{EARLY_WRONG}'", 1),
                 f'the subscription to {EARLY_WRONG} once a String publisher is there')
        wait_for(driver, node, counts, right.get_subscription_count, f"the recorder's match on {EARLY_WRONG}")
        for text in ('after', 'the wrong', 'type'):
            driver.send(EARLY_WRONG, String(data=text), publisher=right)
        driver.acked(node, EARLY_WRONG, publisher=right)
    finally:
        close(context, other)


def values(raw: bytes, cls: type):
    """Every value of a CDR message bit for bit (NaN payloads too), without CDR's padding bytes, which are not part
    of a message (rmw leaves them as the memory held)."""
    def plain(value):
        if hasattr(value, 'get_fields_and_field_types'):
            return tuple(plain(getattr(value, name)) for name in value.get_fields_and_field_types())
        if isinstance(value, float):
            return struct.pack('<d', value)
        if isinstance(value, (array.array, np.ndarray)):
            return value.tobytes()
        if isinstance(value, (list, tuple)):
            return tuple(plain(v) for v in value)
        return value
    return plain(deserialize_message(raw, cls))


@pytest.mark.fuzz
def test_after_the_fuzz_the_bag_is_readable_and_holds_every_message_sent(recorder) -> None:
    for fuzz, kind in ((test_a_message_of_any_content_is_recorded, 'fuzzed'),
                       (test_a_burst_is_recorded_whole, 'bursts'),
                       (test_a_publisher_of_another_type_on_a_recorded_topic_is_logged, 'other_types')):
        if not recorder.running().counts[kind]:
            fuzz(recorder)
    if not recorder.running().driver.sent[EARLY_WRONG]:
        test_a_topic_whose_first_publisher_has_another_type_is_recorded_from_the_right_one(recorder)
    node, driver, bag, counts = recorder.running()  # stopped below: the next test's recorder is a fresh one
    assert counts['tried'] >= 40 and counts['rejected'] > 0, counts
    for topic in TOPICS:  # each acknowledgement may wait for the writer's next heartbeat (3 s)
        driver.acked(node, topic)
    assert stop(node, timeout=120) == 0, node.output()[-3000:]
    with AnyReader([bag]) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        recorded: dict[str, list[bytes]] = {}
        for connection, _, raw in reader.messages():
            recorded.setdefault(connection.topic, []).append(bytes(raw))
    assert types == {**{t: type_name(c) for t, c in TOPICS.items()}, EARLY_WRONG: 'std_msgs/msg/String'}
    for topic, sent in driver.sent.items():
        got = recorded.get(topic, [])
        assert len(got) == len(sent), f'{topic}: {len(got)} of the {len(sent)} messages sent are in the bag'
        cls = String if topic == EARLY_WRONG else TOPICS[topic]
        differ = [k for k, (a, b) in enumerate(zip(got, sent)) if values(a, cls) != values(b, cls)]
        assert not differ, f'{topic}: messages {differ} of the bag do not hold the values sent'
    counts['recorded'] = sum(len(m) for m in recorded.values())
    assert 'Traceback' not in node.output()
