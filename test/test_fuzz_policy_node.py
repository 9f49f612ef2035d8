"""The policy node under fuzzed input over real DDS: malformed graphs and camera poses are dropped, one log line
each, the node keeps running, and a good graph afterwards is still decided on.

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
from asr_msgs.msg import DecisionRequest, EpisodeStatus, TopoGraph
from geometry_msgs.msg import Point, PoseStamped
from hypothesis import given, settings
from hypothesis import strategies as st

from asr_common import names
from asr_common.geometry import camera_pose
from asr_common.node_runtime import reliable_latched
from asr_common.ros_convert import pose_msg

sys.path.insert(0, str(Path(__file__).resolve().parent / 'support'))
from graph_fuzz import CORRUPTIONS, FUZZ, corrupt, valid_graphs  # noqa: E402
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


@pytest.fixture(scope='module')
def policy(tmp_path_factory):
    """A policy node that has asked for the graph of step 1, and the driver that answers it."""
    argv = ['policy', '--ros-args', '-p', 'graph_timeout:=0.0', '-p', 'bev_timeout:=0.5']
    with node_and_driver(argv, log=tmp_path_factory.mktemp('fuzz') / 'policy.log', ready='waits for the bridge',
                         driver=PolicyDriver, connected=lambda d: d.status.get_subscription_count() and
                         d.graph.get_subscription_count()) as (node, driver):
        driver.pose.publish(PoseStamped(pose=pose_msg(camera_pose(ROBOT, yaw=0.0))))
        driver.status.publish(EpisodeStatus(episode_id=EPISODE, frames_used=1, frame_budget=200, motions=0,
                                            motion=EpisodeStatus.MOTION_IDLE,
                                            last_outcome=EpisodeStatus.OUTCOME_NONE))
        driver.spin_until(lambda: any(r.step_id == 1 for r in driver.requests), timeout=60)
        yield node, driver


def good_graph() -> TopoGraph:
    """Skeleton node 0, a candidate 1 m off it that sees unexplored space, the robot's node 2 on node 0."""
    positions = [(1.0, 0.0, 1.2), (1.0, 1.0, 1.2), tuple(ROBOT)]
    return TopoGraph(
        episode_id=EPISODE, step_id=1, node_positions=[Point(x=x, y=y, z=z) for x, y, z in positions],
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
