"""The mapping node under fuzzed frames over real DDS: every frame with a malformed part is accounted for
(dropped, and counted in map_updated, or integrated where the part is still usable), the node keeps running,
and a good frame afterwards is integrated.

Each example is one 16x16 frame (test/support/frame_publisher.py) with one part corrupted
by hypothesis (derandomized): image data cut short, a step too small, zero or huge
dimensions, an unknown encoding, a camera matrix of zeros or NaN, a pose that is NaN or
has no orientation, a depth of NaN or infinity.
"""

from __future__ import annotations

import math
import sys
from contextlib import contextmanager
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pytest
from asr_msgs.msg import EpisodeStatus
from hypothesis import given, settings
from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).resolve().parent / 'support'))
from frame_publisher import LATCHED, FramePublisher, frame_parts  # noqa: E402
from graph_fuzz import FUZZ, STATUS_STAMPS, publish_fuzzed_status, status_at  # noqa: E402
from node_under_test import NodeFixture, Turns, node_and_driver  # noqa: E402
from processes import Running, wait_for_text  # noqa: E402

IMAGE = ('truncated', 'short_step', 'zero_width', 'huge_height', 'unknown_encoding')
CORRUPTIONS = {'colour': IMAGE, 'depth': (*IMAGE, 'nan_depth'), 'info': ('zero_k', 'nan_k', 'zero_size'),
               'pose': ('nan_position', 'zero_quaternion', 'inf_orientation')}


def corrupt(part: str, msg, how: str, data) -> None:
    if how == 'truncated':
        msg.data = bytes(msg.data)[:data.draw(st.integers(0, len(msg.data) - 1))]
    elif how == 'short_step':
        msg.step = data.draw(st.integers(0, msg.step - 1))
    elif how == 'zero_width':
        msg.width = 0
    elif how == 'huge_height':
        msg.height = data.draw(st.sampled_from([17, 2**16, 2**31, 2**32 - 1]))
    elif how == 'unknown_encoding':
        msg.encoding = data.draw(st.sampled_from(['', 'bayer_rggb8', 'yuv422', '8UC3', 'no such encoding']))
    elif how == 'nan_depth':
        msg.encoding, msg.step = '32FC1', msg.width * 4
        value = data.draw(st.sampled_from([math.nan, math.inf, -1.0]))
        msg.data = np.full(msg.width * msg.height, value, '<f4').tobytes()
    elif how == 'zero_k':
        msg.k = [0.0] * 9
    elif how == 'nan_k':
        msg.k = [math.nan] * 9
    elif how == 'zero_size':
        msg.width = msg.height = 0
    elif how == 'nan_position':
        msg.pose.position.x = math.nan
    elif how == 'zero_quaternion':
        msg.pose.orientation.w = 0.0
    elif how == 'inf_orientation':
        msg.pose.orientation.z = math.inf


@st.composite
def corruptions(draw) -> tuple[str, str]:
    part = draw(st.sampled_from(sorted(CORRUPTIONS)))
    return part, draw(st.sampled_from(CORRUPTIONS[part]))


class Mapping(NamedTuple):
    """A running mapping node, the driver that feeds it, and what the tests have sent it: frames, statuses."""

    node: Running
    frames: FramePublisher
    sent: dict[str, int]


@contextmanager
def mapping_node(folder: Path, *, good_frame: bool = False):
    """A mapping node and its driver; with ``good_frame``, once it has integrated one good frame."""
    argv = ['mapping', '--ros-args', '-p', 'sensor_qos:=latched', '-p', 'sync_timeout:=0.5', '-p', 'iterations:=1']
    with node_and_driver(argv, log=folder / 'mapping.log', ready='Mapping at', driver=FramePublisher,
                         connected=lambda d: min(p.get_subscription_count() for p in d.publishers.values()) > 0
                         ) as (node, frames):
        mapping = Mapping(node, frames, {'frames': 0, 'statuses': 0})
        if good_frame:
            send_good_frame(mapping)
        yield mapping


@pytest.fixture(scope='module')
def turns():
    """The module's mapping nodes take turns: one runs at a time."""
    with Turns() as node_turns:
        yield node_turns


@pytest.fixture(scope='module')
def mapping(tmp_path_factory, turns) -> NodeFixture[Mapping]:
    """The node of the frame fuzz."""
    return NodeFixture(lambda: mapping_node(tmp_path_factory.mktemp('fuzz_frames')), turns)


@pytest.fixture(scope='module')
def mapping_for_statuses(tmp_path_factory, turns) -> NodeFixture[Mapping]:
    """The node of the status fuzz, apart: a status that starts a new episode resets the frame fuzz's counts.
    Its one good frame, stamped 1 s, bounds the stamps of a status it takes (60 s past the newest frame)."""
    return NodeFixture(lambda: mapping_node(tmp_path_factory.mktemp('fuzz_statuses'), good_frame=True), turns)


def send_good_frame(mapping: Mapping) -> None:
    """Send the next good frame and wait until it is integrated."""
    node, frames, sent = mapping
    before = frames.frames()
    sent['frames'] += 1
    for name, msg in frame_parts(sent['frames']).items():
        frames.publishers[name].publish(msg)
    frames.spin_until(lambda: _accounted(node, frames) >= sent['frames'] and frames.frames() == before + 1,
                      timeout=60)


def _accounted(node, frames: FramePublisher) -> int:
    assert node.process.poll() is None, f'the mapping node died:\n{node.output()[-3000:]}'
    update = frames.updates[-1] if frames.updates else None
    return update.frames_integrated + update.frames_dropped if update else 0


@pytest.mark.fuzz
@settings(FUZZ, max_examples=60)
@given(which=corruptions(), data=st.data())
def test_a_frame_with_a_malformed_part_is_accounted_for_and_the_node_keeps_running(mapping, which, data) -> None:
    node, frames, sent = mapping.running()
    part, how = which
    parts = frame_parts(sent['frames'] + 1)
    corrupt(part, parts[part], how, data)  # first: a draw may end the example before anything is sent
    sent['frames'] += 1
    for name, msg in parts.items():
        frames.publishers[name].publish(msg)
    frames.spin_until(lambda: _accounted(node, frames) >= sent['frames'], timeout=60)


@pytest.mark.fuzz
def test_after_the_fuzz_a_good_frame_is_integrated(mapping) -> None:
    if not mapping.running().sent['frames']:
        test_a_frame_with_a_malformed_part_is_accounted_for_and_the_node_keeps_running(mapping)
    node, frames, sent = mapping.running()
    assert sent['frames'] >= 60, sent
    before = frames.frames()
    send_good_frame(mapping.running())
    dropped = frames.updates[-1].frames_dropped
    assert dropped >= 50  # nearly every corrupted frame was dropped, each counted
    print(f"mapping node: {sent['frames'] - 1} corrupted frames, {dropped} dropped, {before} integrated")


def status_publisher(frames: FramePublisher):
    if not hasattr(frames, 'status_pub'):
        frames.status_pub = frames.node.create_publisher(EpisodeStatus, 'episode_status', LATCHED)
        frames.spin_until(lambda: frames.status_pub.get_subscription_count() > 0, timeout=60)
    return frames.status_pub


@pytest.mark.fuzz
@settings(FUZZ, max_examples=40)
@given(episode=st.text(max_size=300), **STATUS_STAMPS)
def test_statuses_of_any_episode_id_and_stamp_are_taken_or_ignored(mapping_for_statuses, episode, sec,
                                                                    nanosec) -> None:
    node, frames, sent = mapping_for_statuses.running()
    publish_fuzzed_status(status_publisher(frames), node, sent, status_at(sec, nanosec, episode_id=episode))


@pytest.mark.fuzz
def test_after_the_statuses_a_new_episode_starts_an_empty_map_that_takes_its_frames(mapping_for_statuses) -> None:
    if not mapping_for_statuses.running().sent['statuses']:
        test_statuses_of_any_episode_id_and_stamp_are_taken_or_ignored(mapping_for_statuses)
    node, frames, sent = mapping_for_statuses.running()
    assert sent['statuses'] >= 40, sent
    # One topic is in order: once this status is taken, every fuzzed one is. It is stamped as late as a status
    # may be (60 s after the newest frame), so no fuzzed one that was taken is newer, and it is always taken.
    status_publisher(frames).publish(status_at(sent['frames'] + 60, episode_id='fence'))
    wait_for_text(node, "'fence'", timeout=60)
    first = 1000  # past every fuzzed stamp that could open an episode (at most 60 s past the good frame's 1 s)
    for name, msg in frame_parts(first).items():
        frames.publishers[name].publish(msg)
    frames.spin_until(lambda: any(u.header.stamp.sec == first for u in frames.updates), timeout=60)
    status_publisher(frames).publish(status_at(first, episode_id='after the fuzz'))  # after its first frame
    for name, msg in frame_parts(first + 1).items():
        frames.publishers[name].publish(msg)
    frames.spin_until(lambda: any(u.episode_id == 'after the fuzz' and u.frames_integrated == 2
                                  for u in frames.updates), timeout=60)
    last = next(u for u in frames.updates if u.episode_id == 'after the fuzz' and u.frames_integrated == 2)
    assert last.frames_dropped == 0 and node.process.poll() is None
    print(f"mapping node: {sent['statuses']} fuzzed statuses, then a new episode's map of its 2 frames")
