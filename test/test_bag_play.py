"""asr_bag_play over DDS: the committed sample bag played into the recorder and into test subscribers."""

from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path

import pytest
import rclpy
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosgraph_msgs.msg import Clock
from std_srvs.srv import Trigger

sys.path.insert(0, str(Path(__file__).resolve().parent / 'support'))
from processes import ROOT, recorder_argv, start, stop, wait_for_text  # noqa: E402
from ros_watch import Watcher  # noqa: E402

from asr_common.bag.topics import import_message_class  # noqa: E402

SAMPLE = ROOT / 'bags' / 'sample_episode'
RATE = 10.0
VOLATILE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)


def recorded(bag: Path) -> dict[str, list[tuple[int, bytes]]]:
    with AnyReader([bag]) as reader:
        out: dict[str, list[tuple[int, bytes]]] = {}
        for connection, stamp, raw in reader.messages():
            out.setdefault(connection.topic, []).append((stamp, bytes(raw)))
        return out


def types_of(bag: Path) -> dict[str, str]:
    with AnyReader([bag]) as reader:
        return {c.topic: c.msgtype for c in reader.connections}


class RawWatcher(Watcher):
    """Raw subscriptions that keep what arrives per topic."""

    def __init__(self) -> None:
        super().__init__('bag_play_watcher')
        self.received: dict[str, list[bytes]] = {}
        self._subscriptions = []

    def subscribe(self, topic: str, msgtype: str, qos: QoSProfile = VOLATILE) -> None:
        self.received[topic] = []
        self._subscriptions.append(self.node.create_subscription(
            import_message_class(msgtype), topic, self.received[topic].append, qos, raw=True))


@pytest.fixture
def ros() -> RawWatcher:
    rclpy.init()
    watcher = RawWatcher()
    yield watcher
    watcher.node.destroy_node()
    rclpy.try_shutdown()


@pytest.mark.slow
def test_a_played_bag_records_back_byte_for_byte_with_its_qos(tmp_path: Path) -> None:
    types = types_of(SAMPLE)
    copy = tmp_path / 'copy'
    recorder = start(recorder_argv(output=copy, topics=[f'{t} {m}' for t, m in types.items()]),
                     log=tmp_path / 'recorder.log')
    wait_for_text(recorder, 'Recording')
    try:
        player = subprocess.run(['asr_bag_play', str(SAMPLE), '--rate', str(RATE), '--wait-for', *types],
                                capture_output=True, text=True, timeout=300)
    finally:  # a player that fails or times out leaves no recorder behind
        code = stop(recorder)
    assert player.returncode == 0, player.stderr
    original = recorded(SAMPLE)
    assert f'Played {sum(len(m) for m in original.values())} messages' in player.stderr
    assert code == 0, recorder.output()
    replayed = recorded(copy)
    assert {t: [raw for _, raw in m] for t, m in replayed.items()} == {t: [raw for _, raw in m]
                                                                     for t, m in original.items()}
    with AnyReader([SAMPLE]) as before, AnyReader([copy]) as after:
        def qos(reader):
            return {c.topic: {(q.reliability, q.durability) for q in c.ext.offered_qos_profiles}
                    for c in reader.connections}
        assert qos(after) == qos(before)
    # The player keeps to its clock: the copy spans at least the original's span / RATE. Only the lower
    # bound: a loaded machine stretches the copy (6.2 s for 3.0 once, beside the other test worker), and
    # the clock's rate itself is unit-tested with a fake clock (test_playback).
    span = (max(s for m in original.values() for s, _ in m) - min(s for m in original.values() for s, _ in m)) / 1e9
    copy_span = (max(s for m in replayed.values() for s, _ in m) - min(s for m in replayed.values() for s, _ in m))
    assert copy_span / 1e9 > span / RATE * 0.8


@pytest.mark.slow
def test_a_start_offset_sends_the_latched_topics_last_messages_first(tmp_path: Path, ros: RawWatcher) -> None:
    original = recorded(SAMPLE)
    offset_s = 12.0
    start_ns = min(s for m in original.values() for s, _ in m) + int(offset_s * 1e9)
    ros.subscribe('/graph', 'asr_msgs/msg/TopoGraph')  # volatile: it sees only what is sent after it joined
    ros.subscribe('/replayed_goal', 'geometry_msgs/msg/PoseStamped')
    player = start(['asr_bag_play', str(SAMPLE), '--rate', '5', '--start-offset', str(offset_s),
                    '--topics', '/graph', '/goal', '--remap', '/goal:=/replayed_goal',
                    '--wait-for', '/graph', '/replayed_goal'], log=tmp_path / 'player.log')
    ros.spin_until(lambda: player.process.poll() is not None, timeout=120)
    assert player.process.returncode == 0, player.output()
    ros.spin_until(lambda: len(ros.received['/graph']) == len(original['/graph']), timeout=30)
    assert ros.received['/graph'] == [raw for _, raw in original['/graph']]  # all: before the offset too
    after = [raw for s, raw in original['/goal'] if s >= start_ns]
    assert len(after) < len(original['/goal'])
    ros.spin_until(lambda: len(ros.received['/replayed_goal']) == len(original['/goal']), timeout=30)
    assert ros.received['/replayed_goal'] == [raw for _, raw in original['/goal']]
    assert 'latched messages recorded before the start offset first' in player.output()


@pytest.mark.slow
def test_pause_play_next_and_resume_steer_the_playback(tmp_path: Path, ros: RawWatcher) -> None:
    original = recorded(SAMPLE)['/goal']
    ros.subscribe('/goal', 'geometry_msgs/msg/PoseStamped')
    player = start(['asr_bag_play', str(SAMPLE), '--rate', '5', '--topics', '/goal', '--start-paused',
                    '--wait-for', '/goal'], log=tmp_path / 'player.log')
    clients = {name: ros.node.create_client(Trigger, f'/asr_bag_play/{name}')
               for name in ('is_paused', 'play_next', 'resume', 'pause', 'toggle_paused')}
    assert ros.call(clients['is_paused'], Trigger.Request()).success
    for count in (1, 2):
        assert ros.call(clients['play_next'], Trigger.Request()).success
        ros.spin_until(lambda n=count: len(ros.received['/goal']) == n, timeout=30)
    assert ros.call(clients['toggle_paused'], Trigger.Request()).message == 'playing'
    assert not ros.call(clients['play_next'], Trigger.Request()).success  # only while paused
    ros.spin_until(lambda: player.process.poll() is not None, timeout=120)
    assert player.process.returncode == 0, player.output()
    ros.spin_until(lambda: len(ros.received['/goal']) == len(original), timeout=30)
    assert ros.received['/goal'] == [raw for _, raw in original]


def test_clock_loop_and_sigint(tmp_path: Path, ros: RawWatcher) -> None:
    with AnyReader([SAMPLE]) as reader:
        first, last = reader.start_time, reader.end_time
    clocks: list[int] = []
    subscription = ros.node.create_subscription(
        Clock, '/clock', lambda m: clocks.append(m.clock.sec * 10**9 + m.clock.nanosec), 10)
    ros.subscribe('/goal', 'geometry_msgs/msg/PoseStamped')
    player = start(['asr_bag_play', str(SAMPLE), '--rate', '10', '--topics', '/goal', '/clock', '--clock', '100',
                    '--loop', '--wait-for', '/goal'], log=tmp_path / 'player.log')
    goals = len(recorded(SAMPLE)['/goal'])
    ros.spin_until(lambda: len(ros.received['/goal']) > 2 * goals, timeout=120)  # it loops
    assert stop(player, signal.SIGINT) == 0, player.output()
    assert 'Stopped after' in player.output()
    assert "Not playing the bag's own '/clock'" in player.output()
    assert clocks and all(first <= c <= last for c in clocks)
    ros.node.destroy_subscription(subscription)


@pytest.mark.parametrize(('argv', 'sentence'), [
    (['/nonexistent/bag'], "Bag '/nonexistent/bag' does not exist."),
    ([str(ROOT / 'README.md')], 'is not a readable rosbag2 bag'),
    ([str(ROOT / 'bags' / 'sample_episode_map')], 'holds no metadata.yaml'),
    ([str(SAMPLE), '--topics', '/tf'], "Topic '/tf' is not in the bag"),
    ([str(SAMPLE), '--regex', '(('], 'is not a regular expression'),
    ([str(SAMPLE), '--start-offset', '1000'], "lies after the bag's end"),
    ([str(SAMPLE), '--wait-for', '/a@0'], 'is not TOPIC or TOPIC@N'),
])
def test_a_bad_bag_or_topic_is_one_sentence_and_exit_2(argv: list[str], sentence: str) -> None:
    result = subprocess.run(['asr_bag_play', *argv], capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    lines = [line for line in result.stderr.splitlines() if line.startswith('asr_bag_play:')]
    assert len(lines) == 1 and sentence in lines[0], result.stderr


OLD_MAP_UPDATED = '''std_msgs/Header header
uint32 frames_integrated
uint32 frames_dropped
uint32 num_gaussians
uint32 num_occupied
uint32 num_free
uint32 num_frontiers
uint32 num_rois
float64 update_time
'''  # an older definition, without the episode id, as older bags hold it


def bag_with_an_old_definition(path: Path) -> Path:
    """A bag whose /map_updated was recorded with MapUpdated's definition before it carried the episode id."""
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(get_types_from_msg(OLD_MAP_UPDATED, 'asr_msgs/msg/MapUpdated'))
    kind = store.types['asr_msgs/msg/MapUpdated']
    header = store.types['std_msgs/msg/Header'](stamp=store.types['builtin_interfaces/msg/Time'](sec=1, nanosec=0),
                                                frame_id='map')
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        connection = writer.add_connection('/map_updated', 'asr_msgs/msg/MapUpdated', typestore=store)
        raw = store.serialize_cdr(kind(header=header, frames_integrated=1, frames_dropped=0, num_gaussians=0,
                                       num_occupied=0, num_free=0, num_frontiers=0, num_rois=0, update_time=0.0),
                                  'asr_msgs/msg/MapUpdated')
        writer.write(connection, 10**9, raw)
    return path


def test_a_topic_recorded_with_another_definition_than_the_installed_one_is_not_played(tmp_path: Path) -> None:
    bag = bag_with_an_old_definition(tmp_path / 'old')
    result = subprocess.run(['asr_bag_play', str(bag), '--topics', '/map_updated'], capture_output=True, text=True,
                            timeout=60)
    assert result.returncode == 2, result.stderr
    lines = [line for line in result.stderr.splitlines() if line.startswith('asr_bag_play:')]
    assert len(lines) == 1 and 'recorded with another definition of asr_msgs/msg/MapUpdated' in lines[0], lines
