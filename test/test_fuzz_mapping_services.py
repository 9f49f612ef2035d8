"""The mapping node's services under fuzzed requests over real DDS: score_viewpoints with candidate poses that are
NaN, infinite, without orientation or kilometres away, none or too many, and a frame count not yet reached;
save_map into folders it cannot write. Each is refused with its reason or answered, the node keeps running, and
a good request afterwards is still answered.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import NamedTuple

import pytest
from asr_msgs.srv import SaveMap, ScoreViewpoints
from geometry_msgs.msg import Pose
from hypothesis import given, settings
from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).resolve().parent / 'support'))
from frame_publisher import FramePublisher, frame_parts  # noqa: E402
from graph_fuzz import FUZZ  # noqa: E402
from node_under_test import node_and_driver  # noqa: E402
from processes import Running  # noqa: E402

FLOATS = st.one_of(st.sampled_from([math.nan, math.inf, -math.inf, 0.0, 1e4, -1e9]), st.floats(-3.0, 3.0))


@st.composite
def poses(draw) -> Pose:
    pose = Pose()
    pose.position.x, pose.position.y, pose.position.z = (draw(FLOATS) for _ in range(3))
    q = pose.orientation
    q.x, q.y, q.z, q.w = (draw(FLOATS) for _ in range(4))
    return pose


class Mapping(NamedTuple):
    """A running mapping node with a map of one frame, the driver that calls its services, and what the tests have
    tried: scoring requests (and how many were refused), saves."""

    node: Running
    driver: FramePublisher
    tried: dict[str, int]


@pytest.fixture(scope='module')
def mapping(tmp_path_factory):
    argv = ['mapping', '--ros-args', '-p', 'sensor_qos:=latched', '-p', 'iterations:=1',
            '-p', 'scoring_width:=8', '-p', 'scoring_height:=8']
    with node_and_driver(argv, log=tmp_path_factory.mktemp('fuzz') / 'mapping.log', ready='Mapping at',
                         driver=FramePublisher,
                         connected=lambda d: min(p.get_subscription_count() for p in d.publishers.values()) > 0
                         ) as (node, frames):
        for name, msg in frame_parts(1).items():
            frames.publishers[name].publish(msg)
        frames.spin_until(lambda: frames.frames() == 1, timeout=120)
        frames.score = frames.node.create_client(ScoreViewpoints, 'score_viewpoints')
        frames.save = frames.node.create_client(SaveMap, 'save_map')
        yield Mapping(node, frames, {'score': 0, 'refused': 0, 'save': 0})


def good_pose() -> Pose:
    pose = Pose()
    pose.position.z, pose.orientation.w = 0.5, 1.0
    return pose


@pytest.mark.fuzz
@settings(FUZZ, max_examples=40)
@given(candidates=st.lists(poses(), max_size=6), frames_required=st.sampled_from([0, 1, 2, 2**32 - 1]))
def test_a_fuzzed_scoring_request_is_answered_or_refused_with_its_reason(mapping, candidates, frames_required) -> None:
    node, driver, tried = mapping
    answer = driver.call(driver.score, ScoreViewpoints.Request(candidate_poses=[good_pose(), *candidates],
                                                               frames_required=frames_required))
    assert node.process.poll() is None, node.output()[-3000:]
    tried['score'] += 1
    if not answer.success:
        tried['refused'] += 1
        assert answer.message, 'a refusal says why'
    else:
        assert len(answer.unexplored_share) == len(candidates) + 1
        assert all(math.isfinite(v) for v in [*answer.unexplored_share, *answer.exploitation])


@pytest.mark.fuzz
def test_more_candidates_than_a_decision_scores_are_refused(mapping) -> None:
    node, driver, _ = mapping
    answer = driver.call(driver.score, ScoreViewpoints.Request(candidate_poses=[good_pose()] * 100_000))
    assert not answer.success and 'candidates' in answer.message, answer.message
    assert node.process.poll() is None


@pytest.mark.fuzz
@settings(FUZZ, max_examples=8)
@given(directory=st.sampled_from(['/proc/asr_map', '/dev/null/map', 'x' * 5000, '/sys/kernel', '/proc/self/fd/0/map']))
def test_saving_where_nothing_can_be_written_is_refused_with_the_reason(mapping, directory) -> None:
    node, driver, tried = mapping
    answer = driver.call(driver.save, SaveMap.Request(directory=directory))
    tried['save'] += 1
    assert not answer.success and 'Cannot save the map' in answer.message, answer.message
    assert node.process.poll() is None, node.output()[-3000:]


@pytest.mark.fuzz
def test_after_the_fuzz_a_good_request_is_scored_and_the_map_saved(mapping, tmp_path: Path) -> None:
    node, driver, tried = mapping
    if not tried['score']:
        test_a_fuzzed_scoring_request_is_answered_or_refused_with_its_reason(mapping)
    if not tried['save']:
        test_saving_where_nothing_can_be_written_is_refused_with_the_reason(mapping)
    assert tried['score'] >= 40 and tried['save'] >= 5, tried
    answer = driver.call(driver.score, ScoreViewpoints.Request(candidate_poses=[good_pose()], frames_required=1))
    assert answer.success and len(answer.unexplored_share) == 1, answer.message
    saved = driver.call(driver.save, SaveMap.Request(directory=str(tmp_path / 'map')))
    assert saved.success and (tmp_path / 'map' / 'map.ply').is_file(), saved.message
    print(f"mapping services: {tried['score']} fuzzed scoring requests ({tried['refused']} refused), "
          f"{tried['save']} saves refused, then a good request scored and the map saved")
