"""The policy node under fuzzed input over real DDS: malformed graphs and camera poses are dropped, one log line
each, the node keeps running, and a good graph afterwards is still decided on; statuses of any content are taken
or ignored; a malformed BEV is refused and its graph decided on alone.

The graphs come from hypothesis (derandomized: the same messages on every run), each one
valid graph with one corruption (test/support/graph_fuzz.py): features that are not N x 10,
an edge past the last node, a score or a position that is not finite, and more. The graphs
and poses go to one node, the statuses and BEVs to another: a fuzzed status may end the
episode whose graphs the graph fuzz sends, or begin another.
"""

from __future__ import annotations

import itertools
import math
import sys
from contextlib import contextmanager
from pathlib import Path
from typing import NamedTuple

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
from node_under_test import NodeFixture, Turns, node_and_driver  # noqa: E402
from processes import Running  # noqa: E402
from ros_watch import Watcher  # noqa: E402

EPISODE = 'fuzz'
ROBOT = np.array([0.0, 0.0, 1.2])
NEW_EPISODE = 'after the fuzz'  # the episode the node of the statuses begins after them
GRAPHS = settings(FUZZ, max_examples=60)  # each one crosses DDS and waits for the node's log line
NOT_FINITE, POSE_FIELDS = [math.nan, math.inf, -math.inf], ['x', 'y', 'z', 'q']  # q: the quaternion's w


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


class Policy(NamedTuple):
    """A running policy node, the driver that plays the bridge and the skeleton to it, and what the tests have sent
    it: malformed graphs and camera poses, fuzzed statuses, malformed BEVs."""

    node: Running
    driver: PolicyDriver
    tried: dict[str, int]


@contextmanager
def policy_node(folder: Path, *, malformed_poses: bool = False):
    """A policy node that has asked for the graph of step 1, and the driver that answers it; with
    ``malformed_poses``, once it has dropped a camera pose of each value that is not finite in each field."""
    argv = ['policy', '--ros-args', '-p', 'graph_timeout:=0.0', '-p', 'bev_timeout:=0.5', '-p',
            'exit_when_done:=false']  # a fuzzed status may end the episode; the node must stay for the next
    with node_and_driver(argv, log=folder / 'policy.log', ready='waits for the bridge',
                         driver=PolicyDriver, connected=lambda d: d.status.get_subscription_count() and
                         d.graph.get_subscription_count()) as (node, driver):
        driver.pose.publish(PoseStamped(pose=pose_msg(camera_pose(ROBOT, yaw=0.0))))
        driver.status.publish(EpisodeStatus(episode_id=EPISODE, frames_used=1, frame_budget=200, motions=0,
                                            motion=EpisodeStatus.MOTION_IDLE,
                                            last_outcome=EpisodeStatus.OUTCOME_NONE))
        driver.spin_until(lambda: any(r.step_id == 1 for r in driver.requests), timeout=60)
        policy = Policy(node, driver, {'graphs': 0, 'poses': 0, 'statuses': 0, 'bevs': 0})
        for value, field in itertools.product(NOT_FINITE, POSE_FIELDS) if malformed_poses else ():
            drop_a_camera_pose(policy, value, field)
        yield policy


@pytest.fixture(scope='module')
def turns():
    """The module's policy nodes take turns: one runs at a time."""
    with Turns() as node_turns:
        yield node_turns


@pytest.fixture(scope='module')
def policy(tmp_path_factory, turns) -> NodeFixture[Policy]:
    """The node of the graph and pose fuzz."""
    return NodeFixture(lambda: policy_node(tmp_path_factory.mktemp('fuzz_graphs')), turns)


@pytest.fixture(scope='module')
def policy_for_statuses(tmp_path_factory, turns) -> NodeFixture[Policy]:
    """The node of the status and BEV fuzz. It has dropped malformed camera poses before the statuses come: no
    episode a status begins may take one up again."""
    return NodeFixture(lambda: policy_node(tmp_path_factory.mktemp('fuzz_statuses'), malformed_poses=True), turns)


@pytest.fixture(scope='module')
def policy_in_a_new_episode(policy_for_statuses) -> NodeFixture[Policy]:
    """The node of the statuses once the episode after them has asked for its first graph."""
    if not requests_of(policy_for_statuses.running().driver, NEW_EPISODE):
        test_after_the_statuses_a_new_episode_is_decided_afresh(policy_for_statuses)
    return policy_for_statuses


def requests_of(driver: PolicyDriver, episode: str) -> list[int]:
    """The steps of the node's requests in ``episode``, in order."""
    return [r.step_id for r in driver.requests if r.episode_id == episode]


def arrive(driver: PolicyDriver, *, episode: str, step: int, stamp: int) -> None:
    """The robot reached the goal of ``step`` with one more frame (the pose and the status stamped ``stamp`` s);
    wait for the node's request of the next step."""
    arrived = PoseStamped(pose=driver.goals[-1].pose)
    arrived.header.stamp.sec = stamp
    driver.pose.publish(arrived)
    driver.status.publish(status_at(stamp, episode_id=episode, frames_used=step + 1, frame_budget=200,
                                    motions=step, motion=EpisodeStatus.MOTION_IDLE,
                                    last_outcome=EpisodeStatus.OUTCOME_REACHED))
    driver.spin_until(lambda: step + 1 in requests_of(driver, episode), timeout=60)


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
    node, driver, tried = policy.running()
    corrupt(graph, how, data)
    graph.episode_id, graph.step_id = EPISODE, max(requests_of(driver, EPISODE))
    graph.partial = True  # decided at once, without waiting bev_timeout for a BEV that will not come
    driver.graph.publish(graph)
    tried['graphs'] += 1
    _wait_for_lines(node, driver, 'dropped a malformed graph', tried['graphs'])


@pytest.mark.fuzz
@settings(FUZZ, max_examples=20)
@given(value=st.sampled_from(NOT_FINITE), field=st.sampled_from(POSE_FIELDS))
def test_a_camera_pose_that_is_not_finite_is_dropped(policy, value: float, field: str) -> None:
    drop_a_camera_pose(policy.running(), value, field)


def drop_a_camera_pose(policy: Policy, value: float, field: str) -> None:
    """Send a camera pose with ``value`` in ``field`` (a coordinate, or q: the quaternion's w); wait for the node's
    line that it dropped it."""
    node, driver, tried = policy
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
    if not policy.running().tried['graphs']:
        test_a_malformed_graph_is_dropped_and_the_node_keeps_running(policy)
    if not policy.running().tried['poses']:
        test_a_camera_pose_that_is_not_finite_is_dropped(policy)
    node, driver, tried = policy.running()
    assert tried['graphs'] >= GRAPHS.max_examples and tried['poses'] > 0, tried
    step, goals = max(requests_of(driver, EPISODE)), len(driver.goals)
    driver.graph.publish(good_graph(step=step))
    driver.spin_until(lambda: len(driver.goals) > goals, timeout=60)
    goal = driver.goals[-1].pose.position
    assert np.all(np.isfinite([goal.x, goal.y, goal.z]))
    assert node.process.poll() is None
    arrive(driver, episode=EPISODE, step=step, stamp=step)  # the node waits for a graph again, as the graph fuzz needs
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
def test_statuses_of_any_content_are_taken_or_ignored(policy_for_statuses, fields, sec, nanosec) -> None:
    node, driver, tried = policy_for_statuses.running()
    publish_fuzzed_status(driver.status, node, tried, status_at(sec, nanosec, **fields))


@pytest.mark.fuzz
def test_after_the_statuses_a_new_episode_is_decided_afresh(policy_for_statuses) -> None:
    if not policy_for_statuses.running().tried['statuses']:
        test_statuses_of_any_content_are_taken_or_ignored(policy_for_statuses)
    node, driver, tried = policy_for_statuses.running()
    assert tried['statuses'] >= 40, tried
    # The poses so far are stamped 0, so a new episode's status may be stamped at most 60 s: no taken one is newer.
    driver.status.publish(status_at(60, episode_id=NEW_EPISODE, frames_used=1, frame_budget=200,
                                    motion=EpisodeStatus.MOTION_IDLE, last_outcome=EpisodeStatus.OUTCOME_NONE))
    # The pose goes only once the node has taken that status, and with it every fuzzed one before it (one topic,
    # in order): a pose stamped 60 s that overtook them would let a queued one stamped up to 120 s be taken, and
    # the status of 60 s be ignored as older than that episode.
    _wait_for_lines(node, driver, f"Episode '{NEW_EPISODE}' begins", 1)
    pose = PoseStamped(pose=pose_msg(camera_pose(ROBOT, yaw=0.0)))
    pose.header.stamp.sec = 60
    driver.pose.publish(pose)
    try:
        driver.spin_until(lambda: 1 in requests_of(driver, NEW_EPISODE), timeout=60,
                          what="the new episode's first request", running=node)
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
def test_a_malformed_bev_is_refused_and_its_graph_decided_on_alone(policy_in_a_new_episode, how: str, data) -> None:
    node, driver, tried = policy_in_a_new_episode.running()
    pending = requests_of(driver, NEW_EPISODE)
    assert pending, 'the new episode has asked for no graph'
    step = max(pending)  # the pending request
    goals = len(driver.goals)
    driver.bev.publish(bad_bev(how, step, data))
    driver.graph.publish(good_graph(episode=NEW_EPISODE, step=step))
    tried['bevs'] += 1
    _wait_for_lines(node, driver, 'the BEV is unusable', tried['bevs'])
    driver.spin_until(lambda: len(driver.goals) > goals, timeout=60)  # decided on the graph alone
    arrive(driver, episode=NEW_EPISODE, step=step, stamp=60 + step)
    if tried['bevs'] == 16:
        print(f"policy node: {tried['bevs']} malformed BEVs, each refused; every graph decided on alone")
