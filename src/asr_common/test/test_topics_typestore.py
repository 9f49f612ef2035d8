"""Topic list parsing and the type store built from installed .msg files."""

from __future__ import annotations

from pathlib import Path

import pytest
from asr_msgs.msg import TopoGraph

from asr_common.bag.topics import (
    TopicSpec,
    canonical_msgtype,
    import_message_class,
    parse_topic_specs,
)
from asr_common.bag.typestore import build_typestore, definition_mismatch
from asr_common.errors import ConfigError


def test_parse_topic_specs_accepts_short_and_long_type_names() -> None:
    specs = parse_topic_specs(['rgb/image_raw sensor_msgs/msg/Image', '/clock  rosgraph_msgs/Clock'])
    assert specs == [
        TopicSpec('rgb/image_raw', 'sensor_msgs/msg/Image'),
        TopicSpec('/clock', 'rosgraph_msgs/msg/Clock'),
    ]


@pytest.mark.parametrize(
    ('entries', 'phrase'),
    [
        ([], 'empty'),
        (['rgb/image_raw'], "must be '<topic> <package>/msg/<Type>'"),
        (['rgb//image sensor_msgs/msg/Image'], 'not a valid ROS topic name'),
        (['1abc sensor_msgs/msg/Image'], 'not a valid ROS topic name'),
        (['a sensor_msgs/msg/image'], 'is not a message type name'),
        (['a std_msgs/msg/Header', 'a std_msgs/msg/Header'], 'listed twice'),
    ],
)
def test_parse_topic_specs_rejects(entries: list[str], phrase: str) -> None:
    with pytest.raises(ConfigError, match=phrase):
        parse_topic_specs(entries)


def test_canonical_msgtype() -> None:
    assert canonical_msgtype('asr_msgs/TopoGraph') == 'asr_msgs/msg/TopoGraph'


def test_import_message_class() -> None:
    assert import_message_class('asr_msgs/msg/TopoGraph') is TopoGraph
    with pytest.raises(ConfigError, match="no Python package 'nope_msgs'"):
        import_message_class('nope_msgs/msg/X')


def test_typestore_embeds_asr_msgs_with_the_ros_type_hash() -> None:
    store = build_typestore(['asr_msgs/msg/TopoGraph', 'asr_msgs/msg/DecisionRecord'])
    assert 'asr_msgs/msg/TopoGraph' in store.fielddefs
    text, _ = store.generate_msgdef('asr_msgs/msg/TopoGraph', ros_version=2)
    assert 'MSG: geometry_msgs/Point' in text
    # rosidl writes the type hash of each interface next to it; rosbags must agree.
    share = next(
        Path(p) / 'share/asr_msgs/msg/TopoGraph.json'
        for p in __import__('os').environ['AMENT_PREFIX_PATH'].split(':')
        if (Path(p) / 'share/asr_msgs/msg/TopoGraph.json').exists()
    )
    assert store.hash_rihs01('asr_msgs/msg/TopoGraph') in share.read_text()


def test_typestore_resolves_nested_custom_types(tmp_path: Path) -> None:
    msg_dir = tmp_path / 'share' / 'demo_msgs' / 'msg'
    msg_dir.mkdir(parents=True)
    (msg_dir / 'Inner.msg').write_text('float64 value\n')
    (msg_dir / 'Outer.msg').write_text('std_msgs/Header header\ndemo_msgs/Inner[] inners\n')
    store = build_typestore(['demo_msgs/msg/Outer'], prefixes=[tmp_path])
    assert {'demo_msgs/msg/Outer', 'demo_msgs/msg/Inner'} <= set(store.fielddefs)
    with pytest.raises(ConfigError, match="'demo_msgs/msg/Missing' is not installed"):
        build_typestore(['demo_msgs/msg/Missing'], prefixes=[tmp_path])


def test_a_recorded_definition_is_compared_field_by_field_with_the_installed_one() -> None:
    installed = build_typestore(['asr_msgs/msg/MapUpdated']).fielddefs
    current = 'std_msgs/Header header\nstring episode_id\n' + ''.join(
        f'uint32 {name}\n' for name in ('frames_integrated', 'frames_dropped', 'num_gaussians', 'num_occupied',
                                        'num_free', 'num_frontiers', 'num_rois')) + (
        'float64 update_time\nuint32 frames_skipped\nbuiltin_interfaces/Time newest_frame\nuint32 frames_waiting\n')
    assert 'episode_id' in dict(installed['asr_msgs/msg/MapUpdated'][1])
    assert definition_mismatch('asr_msgs/msg/MapUpdated', current) == ''
    old = current.replace('string episode_id\n', '')
    assert definition_mismatch('asr_msgs/msg/MapUpdated', old) == 'asr_msgs/msg/MapUpdated'
    assert definition_mismatch('asr_msgs/msg/MapUpdated', '') == ''  # a bag that recorded none: nothing to compare
