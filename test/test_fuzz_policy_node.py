"""The policy node under fuzzed input over real DDS: malformed graphs and camera poses are dropped, one log line
each, the node keeps running, and a good graph afterwards is still decided on; statuses of any content are taken
or ignored; a malformed BEV is refused and its graph decided on alone.

Before issue 17 the node reshaped a TopoGraph without checking it: features that were not
N x 10 or an edge past the last node raised inside the decision and killed the node. The
graphs come from hypothesis (derandomized: the same messages on every run), each one valid
graph with one corruption (test/support/graph_fuzz.py).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from asr_msgs.msg import BevImage, DecisionRequest, EpisodeStatus, TopoGraph
from geometry_msgs.msg import Point, PoseStamped
from hypothesis import given, settings
from hypothesis import strategies as st

from asr_common import names
from asr_common.geometry import camera_pose
from asr_common.node_runtime import reliable_latched
from asr_common.ros_convert import pose_msg

sys.path.insert(0, str(Path(__file__).resolve().parent / 'support'))
from graph_fuzz import (  # noqa: E402
    CORRUPTIONS,
    FUZZ,
    STATUS_STAMPS,
    corrupt,
    publish_fuzzed_status,
    status_at,
    valid_graphs,
)
from node_under_test import node_and_driver  # noqa: E402
from ros_watch import Watcher  # noqa: E402

EPISODE = 'fuzz'
ROBOT = np.array([0.0, 0.0, 1.2])
GRAPHS = settings(FUZZ, max_examples=60)  # each one crosses DDS and waits for the node's log line
tried = {'graphs': 0, 'poses': 0}


class PolicyDriver(Watcher):
    """Plays the bridge and the skeleton to a running policy node."""

    def __init__(self) -> None:
        super().__init__('policy_fuzz')
        qos = reliable_latched(100)
        self.requests: list[DecisionRequest] = []
        self.goals: list[PoseStamped] = []
        self.node.create_subscription(DecisionRequest, names.DECISION_REQUEST, self.requests.append, qos)
        self.node.create_subscription(PoseStamped, 'goal', self.goals.append, qos)
        self.status = self.node.create_publisher(EpisodeStatus, names.EPISODE_STATUS, qos)
        self.pose = self.node.create_publisher(PoseStamped, names.CAMERA_POSE, qos)
        self.graph = self.node.create_publisher(TopoGraph, names.GRAPH, qos)
        self.bev = self.node.create_publisher(BevImage, names.BEV, qos)


@pytest.fixture(scope='module')
def policy(tmp_path_factory):
    """A policy node that has asked for the graph of step 1, and the driver that answers it."""
    argv = ['policy', '--ros-args', '-p', 'graph_timeout:=0.0', '-p', 'bev_timeout:=0.5', '-p',
            'exit_when_done:=false']  # a fuzzed status may end the episode; the node must stay for the next
    with node_and_driver(argv, log=tmp_path_factory.mktemp('fuzz') / 'policy.log', ready='waits for the bridge',
                         driver=PolicyDriver, connected=lambda d: d.status.get_subscription_count() and
                         d.graph.get_subscription_count()) as (node, driver):
        driver.pose.publish(PoseStamped(pose=pose_msg(camera_pose(ROBOT, yaw=0.0))))
        driver.status.publish(EpisodeStatus(episode_id=EPISODE, frames_used=1, frame_budget=200, motions=0,
                                            motion=EpisodeStatus.MOTION_IDLE,
                                            last_outcome=EpisodeStatus.OUTCOME_NONE))
        driver.spin_until(lambda: any(r.step_id == 1 for r in driver.requests), timeout=60)
        yield node, driver


def good_graph(*, episode: str = EPISODE, step: int = 1) -> TopoGraph:
    """Skeleton node 0, a candidate off it (one metre further along y each step) that sees unexplored space, the
    robot's node 2 on node 0."""
    positions = [(1.0, 0.0, 1.2), (1.0, float(step), 1.2), tuple(ROBOT)]
    return TopoGraph(
        episode_id=episode, step_id=step, node_positions=[Point(x=x, y=y, z=z) for x, y, z in positions],
        node_types=[0, 1, 2], node_features=[0.5] * 30, edge_sources=[0, 0], edge_targets=[1, 2],
        edge_lengths=[1.0, 1.0], candidate_nodes=[1], candidate_poses=[pose_msg(camera_pose(np.array(positions[1]),
                                                                                             yaw=1.0))],
        candidate_exploration=[0.5], candidate_exploitation=[0.1], robot_node=2)


def _wait_for_lines(node, driver: PolicyDriver, text: str, count: int) -> None:
    """Spin until the node's log holds ``count`` lines with ``text``; fail at once if the node died."""
    def logged() -> bool:
        assert node.process.poll() is None, f'the policy node died:\n{node.output()[-3000:]}'
        return node.output().count(text) >= count
    driver.spin_until(logged, timeout=60)


@pytest.mark.fuzz
@GRAPHS
@given(graph=valid_graphs(), how=st.sampled_from(CORRUPTIONS), data=st.data())
def test_a_malformed_graph_is_dropped_and_the_node_keeps_running(policy, graph: TopoGraph, how: str, data) -> None:
    node, driver = policy
    corrupt(graph, how, data)
    graph.episode_id, graph.step_id = EPISODE, 1
    graph.partial = True  # decided at once, without waiting bev_timeout for a BEV that will not come
    driver.graph.publish(graph)
    tried['graphs'] += 1
    _wait_for_lines(node, driver, 'dropped a malformed graph', tried['graphs'])


@pytest.mark.fuzz
@settings(FUZZ, max_examples=20)
@given(value=st.sampled_from([math.nan, math.inf, -math.inf]), field=st.sampled_from(['x', 'y', 'z', 'q']))
def test_a_camera_pose_that_is_not_finite_is_dropped(policy, value: float, field: str) -> None:
    node, driver = policy
    pose = pose_msg(camera_pose(ROBOT, yaw=0.0))
    if field == 'q':
        pose.orientation.w = value
    else:
        setattr(pose.position, field, value)
    driver.pose.publish(PoseStamped(pose=pose))
    tried['poses'] += 1
    _wait_for_lines(node, driver, 'Dropped a camera pose', tried['poses'])


@pytest.mark.fuzz
def test_after_the_fuzz_a_good_graph_is_still_decided_on(policy) -> None:
    node, driver = policy
    assert tried['graphs'] >= GRAPHS.max_examples and tried['poses'] > 0, tried  # the fuzz ran first, in this module
    driver.graph.publish(good_graph())
    driver.spin_until(lambda: len(driver.goals) > 0, timeout=60)
    goal = driver.goals[-1].pose.position
    assert np.all(np.isfinite([goal.x, goal.y, goal.z]))
    assert node.process.poll() is None
    print(f"policy node: {tried['graphs']} malformed graphs, {tried['poses']} malformed poses, each dropped")


FIELDS = st.fixed_dictionaries({
    'episode_id': st.one_of(st.just(EPISODE), st.text(max_size=200)),
    'frames_used': st.integers(0, 2**32 - 1), 'frame_budget': st.integers(0, 2**32 - 1),
    'path_length': st.floats(allow_nan=True, allow_infinity=True), 'done': st.booleans(),
    'done_reason': st.integers(0, 255), 'motion': st.integers(0, 255), 'last_outcome': st.integers(0, 255),
    'motions': st.integers(0, 2**64 - 1), 'step': st.integers(0, 2**64 - 1),
})


@pytest.mark.fuzz
@settings(FUZZ, max_examples=40)
@given(fields=FIELDS, **STATUS_STAMPS)
def test_statuses_of_any_content_are_taken_or_ignored(policy, fields, sec, nanosec) -> None:
    node, driver = policy
    assert driver.goals, 'after the good graph: a status may end that episode'
    publish_fuzzed_status(driver.status, node, tried, status_at(sec, nanosec, **fields))


@pytest.mark.fuzz
def test_after_the_statuses_a_new_episode_is_decided_afresh(policy) -> None:
    node, driver = policy
    assert tried.get('statuses', 0) >= 40, tried
    # The poses so far are stamped 0, so a new episode's status may be stamped at most 60 s: no taken one is newer.
    driver.status.publish(status_at(60, episode_id='after the fuzz', frames_used=1, frame_budget=200,
                                    motion=EpisodeStatus.MOTION_IDLE, last_outcome=EpisodeStatus.OUTCOME_NONE))
    # The pose goes only once the node has taken that status, and with it every fuzzed one before it (one topic,
    # in order): a pose stamped 60 s that overtook them would let a queued one stamped up to 120 s be taken, and
    # the status of 60 s be ignored as older than that episode.
    _wait_for_lines(node, driver, "Episode 'after the fuzz' begins", 1)
    pose = PoseStamped(pose=pose_msg(camera_pose(ROBOT, yaw=0.0)))
    pose.header.stamp.sec = 60
    driver.pose.publish(pose)
    try:
        driver.spin_until(lambda: any(r.episode_id == 'after the fuzz' and r.step_id == 1 for r in driver.requests),
                          timeout=60, what="the new episode's first request", running=node)
    except AssertionError as exc:  # which episodes the node asked for, to read a rare failure by
        raise AssertionError(f'{exc}\nthe last requests: {[(r.episode_id, r.step_id) for r in driver.requests[-8:]]}'
                             ) from None
    assert node.process.poll() is None
    # Each malformed pose was dropped once: none was kept and handed again to the episodes the statuses began.
    assert node.output().count('Dropped a camera pose') == tried['poses'], node.output()[-3000:]
    print(f"policy node: {tried['statuses']} fuzzed statuses, then a new episode's first request")


def bad_bev(how: str, step: int, data) -> BevImage:
    """A 2 x 4 x 4 BEV of ``step`` broken as ``how`` says."""
    bev = BevImage(step_id=step, resolution=0.1, height=4, width=4, channels=['known', 'free'], data=[0.5] * 32)
    if how == 'short':
        bev.data = [0.5] * data.draw(st.integers(0, 31))
    elif how == 'long':
        bev.data = [0.5] * data.draw(st.integers(33, 5000))
    elif how == 'no_channels':
        bev.channels = []
    elif how == 'huge':
        bev.height = bev.width = data.draw(st.sampled_from([2**16, 2**32 - 1]))
    elif how == 'empty':
        bev.height, bev.data = 0, []
    elif how == 'not_finite':
        values = np.full(32, 0.5, np.float32)
        values[data.draw(st.integers(0, 31))] = data.draw(st.sampled_from([math.nan, math.inf, -math.inf]))
        bev.data = values
    elif how == 'resolution':
        bev.resolution = data.draw(st.sampled_from([0.0, -0.1, math.nan, math.inf]))
    return bev


@pytest.mark.fuzz
@settings(FUZZ, max_examples=16)
@given(how=st.sampled_from(['short', 'long', 'no_channels', 'huge', 'empty', 'not_finite', 'resolution']),
       data=st.data())
def test_a_malformed_bev_is_refused_and_its_graph_decided_on_alone(policy, how: str, data) -> None:
    node, driver = policy
    pending = [r.step_id for r in driver.requests if r.episode_id == 'after the fuzz']
    assert pending, 'the new episode has asked for no graph (see the test before)'
    step = max(pending)  # the pending request
    goals = len(driver.goals)
    driver.bev.publish(bad_bev(how, step, data))
    driver.graph.publish(good_graph(episode='after the fuzz', step=step))
    tried['bevs'] = tried.get('bevs', 0) + 1
    _wait_for_lines(node, driver, 'the BEV is unusable', tried['bevs'])
    driver.spin_until(lambda: len(driver.goals) > goals, timeout=60)  # decided on the graph alone
    arrived = PoseStamped(pose=driver.goals[-1].pose)  # the robot reached the goal, with one more frame
    arrived.header.stamp.sec = 60 + step
    driver.pose.publish(arrived)
    driver.status.publish(status_at(60 + step, episode_id='after the fuzz', frames_used=step + 1, frame_budget=200,
                                    motions=step, motion=EpisodeStatus.MOTION_IDLE,
                                    last_outcome=EpisodeStatus.OUTCOME_REACHED))
    driver.spin_until(lambda: any(r.episode_id == 'after the fuzz' and r.step_id == step + 1 for r in driver.requests),
                      timeout=60)
    if tried['bevs'] == 16:
        print(f"policy node: {tried['bevs']} malformed BEVs, each refused; every graph decided on alone")
