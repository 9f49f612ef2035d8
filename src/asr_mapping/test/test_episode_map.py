"""A status naming a new episode starts an empty map: the new episode's frames that came first are taken again,
the old episode's are left out, and map_updated names the episode."""

from __future__ import annotations

import sys
from pathlib import Path

from asr_msgs.msg import EpisodeStatus
from std_msgs.msg import Header

from asr_common.ros_convert import stamp_at
from asr_mapping.mapping_core import MappingCore
from asr_mapping.params import PARAMS, mapping_config

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_keyframes import send  # noqa: E402


def core() -> MappingCore:
    return MappingCore(mapping_config({**{name: p.default for name, p in PARAMS.items()}, 'device': 'cpu'}))


def status(episode: str, seconds: float) -> EpisodeStatus:
    return EpisodeStatus(header=Header(stamp=stamp_at(seconds), frame_id='map'), episode_id=episode)


def integrate_all(mapping: MappingCore):
    output = None
    while mapping.ready:
        output = mapping.integrate_next()
    return output


def test_frames_of_the_new_episode_that_came_before_its_status_make_the_map_a_fresh_node_makes() -> None:
    mapping = core()
    assert mapping.on_status(status('first', 1.0))  # logged
    for i in range(3):
        send(mapping, 1.0 + 0.1 * i, 0.1 * i)
    assert integrate_all(mapping).updated.episode_id == 'first' and mapping.frames == 3
    send(mapping, 3.0, 2.0)  # the second episode's first frame, before its status
    integrate_all(mapping)
    assert mapping.frames == 4
    log = mapping.on_status(status('second', 3.0))
    assert 'a new map' in log[0].text and '1 frames of the new episode taken again' in log[0].text
    assert mapping.frames == 0 and mapping.ready == 1
    send(mapping, 3.1, 2.1)
    after = integrate_all(mapping).updated
    fresh = core()
    fresh.on_status(status('second', 3.0))
    send(fresh, 3.0, 2.0), send(fresh, 3.1, 2.1)
    alone = integrate_all(fresh).updated
    assert after.episode_id == 'second' and after.frames_integrated == alone.frames_integrated == 2
    assert (after.num_gaussians, after.num_occupied, after.num_free) == \
        (alone.num_gaussians, alone.num_occupied, alone.num_free)


def test_frames_of_the_episode_before_are_left_out_not_counted_as_drops() -> None:
    mapping = core()
    mapping.on_status(status('first', 1.0))
    send(mapping, 1.0, 0.0)
    integrate_all(mapping)
    send(mapping, 1.1, 0.1)  # queued, not yet integrated, when the next episode begins
    log = mapping.on_status(status('second', 3.0))
    assert '1 queued frames of the old one left out' in log[0].text
    assert mapping.ready == 0 and mapping.frames == 0 and mapping.dropped == 0
    assert mapping.on_status(status('second', 3.5)) == []  # the same episode: nothing changes
    send(mapping, 3.0, 2.0)
    assert mapping.ready == 1 and integrate_all(mapping).updated.episode_id == 'second'


def test_without_any_status_the_map_names_no_episode() -> None:
    mapping = core()
    send(mapping, 1.0, 0.0)
    assert integrate_all(mapping).updated.episode_id == '' and mapping.drop_update().episode_id == ''


def test_frames_before_the_first_status_are_the_first_episodes_own() -> None:
    mapping = core()  # a camera driver up before the robot's status publisher (nav_monitor)
    send(mapping, 1.0, 0.0), send(mapping, 1.1, 0.1)
    integrate_all(mapping)
    assert "Mapping episode 'robot'" in mapping.on_status(status('robot', 5.0))[0].text
    assert mapping.frames == 2
    send(mapping, 1.2, 0.2)  # late, and still before the status's stamp: not an episode that is over
    assert integrate_all(mapping).updated.frames_integrated == 3
