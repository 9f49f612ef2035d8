"""A status naming a new episode: the trajectory starts at its stamp, the old map is left out, requests wait for
the new episode's status and map, and candidate sampling starts its random stream again."""

from __future__ import annotations

import numpy as np
from asr_msgs.msg import DecisionRequest, EpisodeStatus, MapUpdated
from geometry_msgs.msg import PoseStamped
from std_msgs.msg import Header

from asr_common.ros_convert import stamp_at
from asr_skeleton.graph_core import SkeletonCore
from asr_skeleton.params import PARAMS, skeleton_config


def header(seconds: float) -> Header:
    return Header(stamp=stamp_at(seconds), frame_id='map')


def pose(seconds: float, x: float) -> PoseStamped:
    msg = PoseStamped(header=header(seconds))
    msg.pose.position.x, msg.pose.orientation.w = x, 1.0
    return msg


def request(episode: str, frames: int) -> DecisionRequest:
    return DecisionRequest(episode_id=episode, step_id=1, frames_required=frames)


def test_a_new_episode_starts_the_trajectory_at_its_stamp_and_waits_for_its_own_map() -> None:
    core = SkeletonCore(skeleton_config({name: p.default for name, p in PARAMS.items()}))
    seeded = core.rng.random()
    core.on_status(EpisodeStatus(header=header(1.0), episode_id='first'))
    core.add_pose(pose(1.0, 0.0)), core.add_pose(pose(2.0, 1.0))
    core.update = MapUpdated(header=header(2.0), episode_id='first', frames_integrated=2)
    assert core.map_ready(request('first', 2)) and not core.map_ready(request('first', 3))
    assert not core.map_ready(request('second', 1))  # its status has not come
    core.add_pose(pose(5.0, 7.0))  # the second episode's first pose, before its status
    assert core.on_status(EpisodeStatus(header=header(5.0), episode_id='second'))
    assert [p[0] for p in core.trajectory] == [7.0] and core.update is None and core.clouds == {}
    assert core.rng.random() == seeded  # the random stream a new node starts with
    core.add_pose(pose(4.0, 3.0))  # a late pose of the episode before
    assert [p[0] for p in core.trajectory] == [7.0]
    core.update = MapUpdated(header=header(5.0), episode_id='first', frames_integrated=9)  # a late map of it
    assert core.not_ready(request('second', 1)) == "the map is of episode 'first', the request of 'second'"
    assert core.not_ready(request('first', 1)) == "the request is of episode 'first', the bridge's is 'second'"
    core.update = MapUpdated(header=header(5.0), episode_id='second', frames_integrated=1)
    assert core.map_ready(request('second', 1)) and not core.map_ready(request('first', 1))
    assert core.not_ready(request('second', 2)) == 'the map holds 0 frames, not the 2 asked for'


def test_without_episode_ids_every_map_serves() -> None:
    core = SkeletonCore(skeleton_config({name: p.default for name, p in PARAMS.items()}))
    core.update = MapUpdated(header=header(1.0), frames_integrated=1)
    core.add_pose(pose(1.0, 2.0))
    assert core.map_ready(request('', 1)) and core.map_ready(request('any', 1))
    assert np.allclose(core.trajectory, [[2.0, 0.0, 0.0]])


def test_a_request_waits_for_the_camera_pose_of_each_frame_it_asks_for() -> None:
    core = SkeletonCore(skeleton_config({name: p.default for name, p in PARAMS.items()}))
    core.on_status(EpisodeStatus(header=header(1.0), episode_id='first'))
    core.update = MapUpdated(header=header(2.0), episode_id='first', frames_integrated=2)  # before the poses
    assert core.not_ready(request('first', 1)) == ('the trajectory holds 0 camera poses, not those of the 1 frames '
                                                   'asked for')
    core.add_pose(pose(1.0, 0.0))
    assert core.map_ready(request('first', 1)) and not core.map_ready(request('first', 2))
    core.add_pose(pose(2.0, 1.0))
    assert core.map_ready(request('first', 2))


def test_poses_before_the_first_status_stay_in_the_trajectory() -> None:
    core = SkeletonCore(skeleton_config({name: p.default for name, p in PARAMS.items()}))
    core.add_pose(pose(1.0, 0.0))
    core.on_status(EpisodeStatus(header=header(5.0), episode_id='robot'))
    core.add_pose(pose(2.0, 1.0))
    assert [p[0] for p in core.trajectory] == [0.0, 1.0]
