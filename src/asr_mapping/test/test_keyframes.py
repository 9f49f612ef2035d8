"""keyframe_step: a real camera's 30 Hz frames are taken once the camera has moved or turned far enough."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from geometry_msgs.msg import PoseStamped
from std_msgs.msg import Header

from asr_common.errors import ConfigError
from asr_common.geometry import Intrinsics, camera_pose
from asr_common.rgbd_frames import Frame
from asr_common.ros_convert import camera_info_msg, image_msg, pose_msg, stamp_at
from asr_mapping.mapping_core import MappingCore, is_keyframe
from asr_mapping.params import PARAMS, mapping_config

INTRINSICS = Intrinsics(width=16, height=16, fx=8.0, fy=8.0, cx=7.5, cy=7.5)


def frame(x: float, yaw: float = 0.0) -> Frame:
    pose = camera_pose(np.array([x, 0.0, 1.0]), yaw=yaw)
    return Frame(0, np.zeros((16, 16, 3), np.uint8), np.ones((16, 16), np.float32), INTRINSICS, pose.rotation,
                 pose.position)


def test_a_frame_is_taken_after_step_metres_or_step_radians() -> None:
    last = frame(0.0)
    assert is_keyframe(frame(0.1), last, step=0.0) and is_keyframe(frame(0.1), None, step=0.3)
    assert not is_keyframe(frame(0.2), last, step=0.3)
    assert is_keyframe(frame(0.31), last, step=0.3)
    assert not is_keyframe(frame(0.0, yaw=0.2), last, step=0.3)
    assert is_keyframe(frame(0.0, yaw=0.35), last, step=0.3)


def send(core: MappingCore, seconds: float, x: float) -> None:
    header = Header(stamp=stamp_at(seconds), frame_id='rgb_camera_link')
    core.add('colour', image_msg(np.full((16, 16, 3), 128, np.uint8), 'rgb8', header), now_ns=0)
    core.add('depth', image_msg(np.full((16, 16), 2000, np.uint16), '16UC1', header), now_ns=0)
    core.add('info', camera_info_msg(INTRINSICS, header), now_ns=0)
    core.add('pose', PoseStamped(header=Header(stamp=header.stamp, frame_id='map'),
                                 pose=pose_msg(camera_pose(np.array([x, 0.0, 1.0]), yaw=0.0))), now_ns=0)


def test_the_mapping_core_queues_keyframes_only_and_counts_the_rest_as_skipped_not_dropped() -> None:
    params = {name: p.default for name, p in PARAMS.items()}
    core = MappingCore(mapping_config({**params, 'keyframe_step': 0.3, 'device': 'cpu'}))
    for i in range(10):  # 30 Hz frames while the camera moves at 1.5 m/s: 0.05 m apart
        send(core, 1.0 + i / 30, 0.05 * i)
    assert core.ready == 2 and core.skipped == 8 and core.dropped == 0  # at 0 and 0.3 m of 0 to 0.45 m
    every = MappingCore(mapping_config({**params, 'device': 'cpu'}))
    for i in range(10):
        send(every, 1.0 + i / 30, 0.05 * i)
    assert every.ready == 10 and every.skipped == 0


def test_a_skipped_frame_counts_as_taken_in_once_no_keyframe_before_it_waits() -> None:
    params = {name: p.default for name, p in PARAMS.items()}
    core = MappingCore(mapping_config({**params, 'keyframe_step': 0.3, 'device': 'cpu'}))
    send(core, 1.0, 0.0)
    assert core.skip_update() is None  # nothing integrated yet: no map to report
    first = core.integrate_next().updated
    assert (first.newest_frame.sec, first.newest_frame.nanosec, first.frames_skipped) == (1, 0, 0)
    send(core, 2.0, 0.35)  # a keyframe, queued
    send(core, 3.0, 0.4)  # skipped while the keyframe before it waits
    assert core.skip_update() is None
    after = core.integrate_next().updated
    assert (after.header.stamp.sec, after.newest_frame.sec, after.frames_skipped) == (2, 3, 1)
    send(core, 4.0, 0.45)  # skipped, nothing queued: taken in at once
    update = core.skip_update()
    assert update is not None and (update.header.stamp.sec, update.newest_frame.sec) == (2, 4)
    assert update.frames_integrated == 2 and core.skip_update() is None  # said once


def test_each_update_says_how_many_keyframes_wait_behind_it() -> None:
    """The backlog: keyframes paired and queued while the mapper works on the one before."""
    params = {name: p.default for name, p in PARAMS.items()}
    core = MappingCore(mapping_config({**params, 'device': 'cpu'}))
    for i in range(3):
        send(core, 1.0 + i, 0.5 * i)
    assert [core.integrate_next().updated.frames_waiting for _ in range(3)] == [2, 1, 0]
    send(core, 5.0, 2.0)
    send(core, 6.0, 2.5)
    assert core.drop_update().frames_waiting == 2  # every update says it, a drop's too


def test_idle_steps_refine_past_keyframes_only_while_no_frame_waits_and_at_most_so_many_per_keyframe() -> None:
    params = {name: p.default for name, p in PARAMS.items()}
    core = MappingCore(mapping_config({**params, 'idle_steps': 2, 'device': 'cpu'}))
    assert not core.idle_step()  # no keyframe yet
    send(core, 1.0, 0.0)
    send(core, 2.0, 0.3)
    core.integrate_next()
    before = core.mapper.surfels.colours.clone()
    assert not core.idle_step()  # the second frame waits: it comes first
    core.integrate_next()
    integrated = core.mapper.surfels.colours.clone()
    assert core.idle_step() and core.idle_step() and not core.idle_step()
    assert core.idle_steps == 2 and core.frames == 2
    assert not torch.equal(core.mapper.surfels.colours, integrated) and len(before) > 0
    never = MappingCore(mapping_config({**params, 'device': 'cpu'}))
    send(never, 1.0, 0.0)
    never.integrate_next()
    assert not never.idle_step() and never.idle_steps == 0


def test_negative_idle_steps_are_refused_in_one_sentence() -> None:
    params = {name: p.default for name, p in PARAMS.items()}
    with pytest.raises(ConfigError, match='idle_steps must be 0 or more, not -1.'):
        mapping_config({**params, 'idle_steps': -1})
