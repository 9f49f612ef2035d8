"""Every asr_msgs type and the design's standard types, over DDS between processes, into a bag and back."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from mcap.reader import make_reader
from rosbags.highlevel import AnyReader

sys.path.insert(0, str(Path(__file__).resolve().parent / 'support'))
from processes import SUPPORT, recorder_argv, start, stop, wait_for_text, wait_for_written  # noqa: E402
from publish_all_types import ALL_TYPES, topic_for  # noqa: E402
from random_messages import to_plain  # noqa: E402

COUNT = 3


def test_every_type_round_trips_through_a_recorded_bag(tmp_path: Path) -> None:
    bag = tmp_path / 'roundtrip'
    topics = [f'{topic_for(t)} {t}' for t in ALL_TYPES]
    recorder = start(recorder_argv(output=bag, topics=topics), log=tmp_path / 'recorder.log')
    wait_for_text(recorder, 'Recording')
    sent_file = tmp_path / 'sent.json'
    publisher = start(
        [sys.executable, str(SUPPORT / 'publish_all_types.py'), '--out', str(sent_file), '--count', str(COUNT)],
        log=tmp_path / 'publisher.log',
    )
    assert publisher.process.wait(timeout=60) == 0, publisher.output()
    assert stop(recorder) == 0, recorder.output()
    sent = json.loads(sent_file.read_text())

    with AnyReader([bag]) as reader:
        received: dict[str, list] = {}
        for connection, _, raw in reader.messages():
            received.setdefault(connection.topic, []).append(to_plain(reader.deserialize(raw, connection.msgtype)))
        types = {c.topic: c.msgtype for c in reader.connections}
    assert set(received) == set(sent)
    for msgtype in ALL_TYPES:
        topic = topic_for(msgtype)
        assert types[topic] == msgtype
        assert received[topic] == sent[topic], f'{topic} decoded differently'


def test_bag_is_zstd_mcap_with_embedded_ros2msg_schemas(tmp_path: Path) -> None:
    bag = tmp_path / 'schemas'
    topics = [f'{topic_for(t)} {t}' for t in ALL_TYPES]
    recorder = start(recorder_argv(output=bag, topics=topics), log=tmp_path / 'recorder.log')
    wait_for_text(recorder, 'Recording')
    publisher = start(
        [sys.executable, str(SUPPORT / 'publish_all_types.py'), '--out', str(tmp_path / 's.json'), '--count', '1'],
        log=tmp_path / 'publisher.log',
    )
    assert publisher.process.wait(timeout=60) == 0, publisher.output()
    assert stop(recorder) == 0, recorder.output()

    with (bag / 'schemas.mcap').open('rb') as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        assert summary is not None
        schemas = {s.name: s for s in summary.schemas.values()}
        assert {c.message_encoding for c in summary.channels.values()} == {'cdr'}
        assert {i.compression for i in summary.chunk_indexes} == {'zstd'}
        graph = schemas['asr_msgs/msg/TopoGraph']
        assert graph.encoding == 'ros2msg'
        text = graph.data.decode()
        assert 'uint8 NODE_VIEWPOINT=1' in text and 'MSG: geometry_msgs/Pose' in text
        assert sum(1 for _ in reader.iter_messages()) == len(ALL_TYPES)


def test_latched_map_published_before_the_recorder_started_is_recorded(tmp_path: Path) -> None:
    publisher = start([sys.executable, str(SUPPORT / 'latched_publisher.py')], log=tmp_path / 'pub.log')
    wait_for_text(publisher, 'published')
    bag = tmp_path / 'latched'
    recorder = start(
        recorder_argv(output=bag, topics=['occupancy sensor_msgs/msg/PointCloud2']), log=tmp_path / 'rec.log'
    )
    wait_for_text(recorder, "Recording '/occupancy' (sensor_msgs/msg/PointCloud2, reliable, transient_local)")
    wait_for_written(recorder, bag, {'/occupancy': 1})  # the latched sample arrives after matching
    assert stop(recorder) == 0
    stop(publisher)
    with AnyReader([bag]) as reader:
        widths = [reader.deserialize(raw, c.msgtype).width for c, _, raw in reader.messages()]
    assert widths == [7]
