"""The player's decisions without DDS: topic selection, remaps, QoS, latched preambles, the clock, options."""

from __future__ import annotations

import threading

import pytest
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

from asr_common.bag.play_options import DEFAULT_CLOCK_HZ, parse_play_options
from asr_common.bag.playback import (
    PlaybackClock,
    TopicFilter,
    Wake,
    is_latched,
    latched_preamble,
    parse_remaps,
    play_window,
    playback_qos,
    select_topics,
)
from asr_common.errors import BagError, ConfigError

TOPICS = ['/clock', '/depth_to_rgb/image_raw', '/goal', '/graph', '/rgb/camera_info', '/rgb/image_raw']


def offer(reliability: QosReliability, durability: QosDurability) -> Qos:
    zero = QosTime(0, 0)
    return Qos(QosHistory.UNKNOWN, 0, reliability, durability, zero, zero, QosLiveliness.AUTOMATIC, zero, False)


def test_all_topics_play_unless_some_are_named_or_matched() -> None:
    assert select_topics(TOPICS, TopicFilter()) == TOPICS
    assert select_topics(TOPICS, TopicFilter(topics=('goal', '/graph'))) == ['/goal', '/graph']
    assert select_topics(TOPICS, TopicFilter(regex='image_raw$')) == ['/depth_to_rgb/image_raw', '/rgb/image_raw']
    assert select_topics(TOPICS, TopicFilter(topics=('/goal',), regex='^/rgb/')) == [
        '/goal', '/rgb/camera_info', '/rgb/image_raw']


def test_exclusions_apply_after_the_selection() -> None:
    assert select_topics(TOPICS, TopicFilter(exclude_topics=('/clock',))) == TOPICS[1:]
    assert select_topics(TOPICS, TopicFilter(regex='rgb', exclude_regex='depth')) == [
        '/rgb/camera_info', '/rgb/image_raw']


def test_a_named_topic_the_bag_lacks_and_an_empty_selection_are_errors() -> None:
    with pytest.raises(BagError, match="Topic '/odom' is not in the bag"):
        select_topics(TOPICS, TopicFilter(topics=('/odom',)))
    with pytest.raises(BagError, match="Topic '/tf' is not in the bag"):
        select_topics(TOPICS, TopicFilter(exclude_topics=('/tf',)))
    with pytest.raises(BagError, match='No topic'):
        select_topics(TOPICS, TopicFilter(exclude_regex='.'))
    with pytest.raises(ConfigError, match='not a regular expression'):
        select_topics(TOPICS, TopicFilter(regex='('))


def test_remaps_are_absolute_and_malformed_ones_are_refused() -> None:
    assert parse_remaps(['rgb/image_raw:=/camera/image', '/goal:=goal_pose']) == {
        '/rgb/image_raw': '/camera/image', '/goal': '/goal_pose'}
    for bad in ('/goal', ':=/x', '/goal:=', '/goal=/x'):
        with pytest.raises(ConfigError, match='OLD:=NEW'):
            parse_remaps([bad])


def test_the_recorded_qos_is_kept_and_mixed_offers_fall_back_as_ros2_bag_play_does() -> None:
    latched = playback_qos([offer(QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL)], depth=7)
    assert (latched.reliability, latched.durability, latched.depth) == (
        QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL, 7)
    assert is_latched(latched)
    mixed = playback_qos([offer(QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL),
                          offer(QosReliability.BEST_EFFORT, QosDurability.VOLATILE)], depth=3)
    assert (mixed.reliability, mixed.durability) == (QosReliability.BEST_EFFORT, QosDurability.VOLATILE)
    unknown = playback_qos([], depth=10)
    assert (unknown.reliability, unknown.durability) == (QosReliability.RELIABLE, QosDurability.VOLATILE)
    assert not is_latched(unknown)


def test_the_latched_preamble_keeps_the_last_messages_per_topic_in_time_order() -> None:
    messages = [('/map', 1, b'a'), ('/graph', 2, b'b'), ('/map', 3, b'c'), ('/map', 5, b'd'), ('/graph', 4, b'e')]
    assert latched_preamble(messages, depth=2) == [
        ('/graph', 2, b'b'), ('/map', 3, b'c'), ('/graph', 4, b'e'), ('/map', 5, b'd')]
    assert latched_preamble(messages, depth=1) == [('/graph', 4, b'e'), ('/map', 5, b'd')]
    assert latched_preamble([], depth=3) == []


class FakeTime:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def test_the_clock_runs_at_the_rate_and_stands_still_while_paused() -> None:
    now = FakeTime()
    clock = PlaybackClock(start_ns=1_000, rate=2.0, now=now)
    now.t += 1.5
    assert clock.bag_ns() == 1_000 + 3_000_000_000
    clock.pause()
    now.t += 10.0
    assert clock.paused and clock.bag_ns() == 1_000 + 3_000_000_000
    clock.resume()
    now.t += 0.5
    assert clock.bag_ns() == 1_000 + 4_000_000_000
    clock.jump(42)
    assert clock.bag_ns() == 42
    limited = PlaybackClock(start_ns=0, rate=1.0, limit_ns=5_000_000_000, now=now)
    now.t += 60.0
    assert limited.bag_ns() == 5_000_000_000  # it stops at the end of what is played
    assert clock.wait_until(42) is Wake.REACHED
    with pytest.raises(ConfigError):
        PlaybackClock(start_ns=0, rate=0.0)


def test_a_paused_clock_lets_one_message_go_per_step_and_a_stop_ends_any_wait() -> None:
    clock = PlaybackClock(start_ns=0, rate=1.0, paused=True)
    assert not PlaybackClock(start_ns=0, rate=1.0).step()  # only while paused
    waited: list[Wake] = []
    worker = threading.Thread(target=lambda: waited.append(clock.wait_until(5_000_000_000_000)))
    worker.start()
    assert clock.step()
    worker.join(timeout=30)
    assert waited == [Wake.STEPPED]
    assert clock.paused and clock.bag_ns() == 5_000_000_000_000  # the clock moved to the stepped message
    worker = threading.Thread(target=lambda: waited.append(clock.wait_until(10_000_000_000_000)))
    worker.start()
    clock.stop()
    worker.join(timeout=30)
    assert waited == [Wake.STEPPED, Wake.STOPPED]
    assert not clock.step()


def test_the_play_window_is_the_offset_and_duration_within_the_bag() -> None:
    s = 1_000_000_000
    assert play_window(bag_start_ns=10 * s, bag_end_ns=20 * s, start_offset_s=0, duration_s=None) == (10 * s, 20 * s)
    assert play_window(bag_start_ns=10 * s, bag_end_ns=20 * s, start_offset_s=2.5, duration_s=3) == (
        12_500_000_000, 15_500_000_000)
    assert play_window(bag_start_ns=10 * s, bag_end_ns=20 * s, start_offset_s=5, duration_s=60) == (15 * s, 20 * s)
    with pytest.raises(ConfigError, match="after the bag's end"):
        play_window(bag_start_ns=10 * s, bag_end_ns=20 * s, start_offset_s=11, duration_s=None)


def test_the_command_line_takes_ros2_bag_play_options() -> None:
    options = parse_play_options(['bags/x', '-r', '2.5', '--clock', '--topics', '/a', '/b', '--remap', '/a:=/c',
                                  '--start-offset', '1', '--duration', '4', '-l', '-p', '-x', 'depth'])
    assert options.rate == 2.5 and options.clock_hz == DEFAULT_CLOCK_HZ and options.loop and options.start_paused
    assert options.selection == TopicFilter(('/a', '/b'), '', (), 'depth')
    assert options.remaps == {'/a': '/c'} and (options.start_offset_s, options.duration_s) == (1.0, 4.0)
    assert parse_play_options(['bags/x', '--clock', '100']).clock_hz == 100.0
    assert parse_play_options(['bags/x']).clock_hz == 0.0


@pytest.mark.parametrize('argv', [['bags/x', '-r', '0'], ['bags/x', '--start-offset', '-1'],
                                  ['bags/x', '--remap', 'nothing'], ['bags/x', '--qos-depth', '0'], [],
                                  ['bags/x', '--wait-for', '/a@0'], ['bags/x', '--wait-for', '/a@x']])
def test_bad_options_exit_with_status_2(argv: list[str], capsys: pytest.CaptureFixture) -> None:
    with pytest.raises(SystemExit) as exit_info:
        parse_play_options(argv)
    assert exit_info.value.code == 2
    assert 'error:' in capsys.readouterr().err


def test_ros_parameters_set_what_the_options_set_and_win_over_them() -> None:
    options = parse_play_options(['bags/x', '--rate', '2'], {
        'rate': 5.0, 'loop': True, 'topics': ['/a', ''], 'clock': 20.0, 'wait_for': ['/a'], 'start_offset': 1.5})
    assert (options.rate, options.loop, options.clock_hz, options.start_offset_s) == (5.0, True, 20.0, 1.5)
    assert options.selection.topics == ('/a',) and options.wait_for == (('/a', 1),)
    assert parse_play_options(['bags/x', '--wait-for', 'b@3', '/c']).wait_for == (('/b', 3), ('/c', 1))
    assert str(parse_play_options([], {'bag': 'bags/y'}).bag) == 'bags/y'
    assert str(parse_play_options(['bags/x'], {'bag': 'bags/y', 'loop': False}).bag) == 'bags/y'
    with pytest.raises(SystemExit):
        parse_play_options(['bags/x'], {'rate': -1.0})
