"""Splitting a bag of two episodes into one bag each: by log time, by the episode a message names, and a late
message stamped in the episode before."""

from __future__ import annotations

from pathlib import Path

import pytest
from rosbags.highlevel import AnyReader

from asr_common.bag.split import EpisodeStart, split_bag
from asr_common.bag.typestore import build_typestore
from asr_common.bag.writer import EpisodeBagWriter
from asr_common.errors import BagError

STORE = build_typestore(['geometry_msgs/msg/PoseStamped', 'asr_msgs/msg/EpisodeStatus', 'rosgraph_msgs/msg/Clock',
                         'std_msgs/msg/String'])
T = STORE.types
S = 1_000_000_000


def stamp(sec: float):
    return T['builtin_interfaces/msg/Time'](sec=int(sec), nanosec=int(round(sec % 1 * 1e9)))


def pose(sec: float) -> bytes:
    header = T['std_msgs/msg/Header'](stamp=stamp(sec), frame_id='map')
    position = T['geometry_msgs/msg/Point'](x=sec, y=0.0, z=0.0)
    orientation = T['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=0.0, w=1.0)
    msg = T['geometry_msgs/msg/PoseStamped'](header=header, pose=T['geometry_msgs/msg/Pose'](position=position,
                                                                                          orientation=orientation))
    return STORE.serialize_cdr(msg, 'geometry_msgs/msg/PoseStamped')


def status(episode: str, sec: float) -> bytes:
    names = {n for n, _ in STORE.fielddefs['asr_msgs/msg/EpisodeStatus'][1]}
    fields = {n: 0 for n in names} | {'header': T['std_msgs/msg/Header'](stamp=stamp(sec), frame_id='map'),
                                     'episode_id': episode, 'scene': 'two_room', 'message': '', 'done': False,
                                     'path_length': 0.0}
    return STORE.serialize_cdr(T['asr_msgs/msg/EpisodeStatus'](**fields), 'asr_msgs/msg/EpisodeStatus')


def launch_bag(path: Path, messages: list[tuple[str, str, int, bytes]]) -> Path:
    writer = EpisodeBagWriter(path, typestore=STORE)
    for topic, msgtype in {(t, m) for t, m, _, _ in messages}:
        writer.add_topic(topic, msgtype)
    for topic, _, log, raw in messages:
        writer.write(topic, log, raw)
    writer.close()
    return path


def contents(bag: Path) -> list[tuple[str, int]]:
    with AnyReader([bag]) as reader:
        return [(c.topic, log) for c, log, _ in reader.messages()]


def test_each_message_goes_to_its_episode(tmp_path: Path) -> None:
    pose_t, status_t, note_t = 'geometry_msgs/msg/PoseStamped', 'asr_msgs/msg/EpisodeStatus', 'std_msgs/msg/String'
    note = STORE.serialize_cdr(T['std_msgs/msg/String'](data='x'), note_t)
    messages = [
        ('/camera_pose', pose_t, 10 * S, pose(0.0)),
        ('/episode_status', status_t, 11 * S, status('a', 0.0)),
        ('/note', note_t, 12 * S, note),  # no stamp, no episode: by its log time
        ('/camera_pose', pose_t, 21 * S, pose(1.5)),  # late, after the reset, stamped in 'a'
        ('/camera_pose', pose_t, 22 * S, pose(3.0)),  # b's first frame came before b's status
        ('/episode_status', status_t, 23 * S, status('b', 3.0)),
        ('/episode_status', status_t, 24 * S, status('a', 1.5)),  # names 'a': a's bag wherever it is logged
        ('/note', note_t, 25 * S, note),
    ]
    bag = launch_bag(tmp_path / 'launch', messages)
    counts = split_bag(bag, [EpisodeStart('a', 0), EpisodeStart('b', 20 * S)], folder=tmp_path / 'split')
    assert counts == {'a': 5, 'b': 3}
    assert contents(tmp_path / 'split' / 'a') == [('/camera_pose', 10 * S), ('/episode_status', 11 * S),
                                                  ('/note', 12 * S), ('/camera_pose', 21 * S),
                                                  ('/episode_status', 24 * S)]
    assert contents(tmp_path / 'split' / 'b') == [('/camera_pose', 22 * S), ('/episode_status', 23 * S),
                                                  ('/note', 25 * S)]
    with AnyReader([tmp_path / 'split' / 'b']) as reader:  # the bytes as recorded
        raws = [raw for c, _, raw in reader.messages() if c.topic == '/camera_pose']
    assert raws == [pose(3.0)]


def test_bad_starts_and_existing_folders_are_refused(tmp_path: Path) -> None:
    bag = launch_bag(tmp_path / 'launch', [('/camera_pose', 'geometry_msgs/msg/PoseStamped', S, pose(0.0))])
    with pytest.raises(BagError, match='time order'):
        split_bag(bag, [EpisodeStart('a', 5), EpisodeStart('b', 1)], folder=tmp_path / 'out')
    with pytest.raises(BagError, match='time order'):
        split_bag(bag, [EpisodeStart('a', 1), EpisodeStart('a', 5)], folder=tmp_path / 'out')
    with pytest.raises(BagError, match='at least one'):
        split_bag(bag, [], folder=tmp_path / 'out')
    (tmp_path / 'out' / 'a').mkdir(parents=True)
    with pytest.raises(BagError, match='already exists'):
        split_bag(bag, [EpisodeStart('a', 0)], folder=tmp_path / 'out')
