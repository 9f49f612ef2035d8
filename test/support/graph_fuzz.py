"""Hypothesis strategies for TopoGraphs: valid ones, and one corruption of a valid one (asr_policy.graph_check);
the settings of every fuzz test, and the fuzzed episode statuses the mapping, skeleton and policy nodes take.

Shared by the check's unit test and the nodes' fuzz tests over DDS.
"""

from __future__ import annotations

import math

import numpy as np
from asr_msgs.msg import EpisodeStatus, TopoGraph
from geometry_msgs.msg import Point, Pose
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

from asr_common.geometry import camera_pose
from asr_common.ros_convert import pose_msg

FUZZ = settings(max_examples=300, derandomize=True, database=None, deadline=None,
                suppress_health_check=[HealthCheck.too_slow])
BAD_FLOATS = st.sampled_from([math.nan, math.inf, -math.inf])
STATUS_STAMPS = {'sec': st.integers(0, 2**31 - 1), 'nanosec': st.integers(0, 10**9 - 1)}  # the past to far beyond


def status_at(sec: int, nanosec: int = 0, **fields) -> EpisodeStatus:
    """An episode status stamped ``sec`` s and ``nanosec`` ns, with ``fields``."""
    status = EpisodeStatus(**fields)
    status.header.stamp.sec, status.header.stamp.nanosec = sec, nanosec
    return status


def publish_fuzzed_status(publisher, running, tried: dict, status: EpisodeStatus) -> None:
    """Send one fuzzed status, count it in ``tried['statuses']``, and fail if the node died."""
    publisher.publish(status)
    tried['statuses'] = tried.get('statuses', 0) + 1
    assert running.process.poll() is None, running.output()[-3000:]


@st.composite
def valid_graphs(draw) -> TopoGraph:
    """A connected graph: a chain of skeleton nodes, the robot on the first, candidates hanging off the chain."""
    chain = draw(st.integers(1, 6))
    candidates = draw(st.integers(0, 4))
    rng = np.random.default_rng(draw(st.integers(0, 2**16)))
    positions = rng.uniform(-5, 5, (chain + candidates + 1, 3))
    robot = chain + candidates
    sources = [*range(chain - 1), *rng.integers(0, chain, candidates), 0]
    targets = [*range(1, chain), *range(chain, chain + candidates), robot]
    lengths = [float(np.linalg.norm(positions[a] - positions[b])) for a, b in zip(sources, targets)]
    return TopoGraph(
        episode_id='e', step_id=1, node_positions=[Point(x=x, y=y, z=z) for x, y, z in positions.tolist()],
        node_types=[0] * chain + [1] * candidates + [2], node_features=rng.uniform(0, 1, len(positions) * 10).tolist(),
        edge_sources=[int(s) for s in sources], edge_targets=[int(t) for t in targets], edge_lengths=lengths,
        candidate_nodes=list(range(chain, chain + candidates)),
        candidate_poses=[pose_msg(camera_pose(positions[k], yaw=float(k))) for k in range(chain, chain + candidates)],
        candidate_exploration=rng.uniform(0, 1, candidates).tolist(),
        candidate_exploitation=rng.uniform(0, 1, candidates).tolist(), robot_node=robot)


def corrupt(graph: TopoGraph, how: str, data) -> None:
    nodes = len(graph.node_positions)
    if how == 'feature_count':
        graph.node_features = list(graph.node_features) + [0.5] * data.draw(st.integers(1, 9))
    elif how == 'type_count':
        graph.node_types = list(graph.node_types)[:-1]
    elif how == 'bad_type':
        graph.node_types = [*list(graph.node_types)[:-1], data.draw(st.integers(3, 255))]
    elif how == 'edge_past_nodes':
        graph.edge_sources = [*graph.edge_sources, data.draw(st.integers(nodes, 2**32 - 1))]
        graph.edge_targets = [*graph.edge_targets, 0]
        graph.edge_lengths = [*graph.edge_lengths, 1.0]
    elif how == 'edge_count':
        graph.edge_lengths = [*graph.edge_lengths, 1.0]
    elif how == 'edge_length':
        graph.edge_lengths = [*list(graph.edge_lengths)[:-1], data.draw(st.one_of(BAD_FLOATS, st.just(-1.0)))]
    elif how == 'position':
        graph.node_positions[-1].x = data.draw(BAD_FLOATS)
    elif how == 'feature_value':
        graph.node_features = [*list(graph.node_features)[:-1], data.draw(BAD_FLOATS)]
    elif how == 'robot_node':
        graph.robot_node = data.draw(st.integers(nodes, 2**32 - 1))
    elif how == 'candidate_past_nodes':
        graph.candidate_nodes = [*graph.candidate_nodes, data.draw(st.integers(nodes, 2**32 - 1))]
        graph.candidate_poses = [*graph.candidate_poses, Pose()]
        graph.candidate_exploration = [*graph.candidate_exploration, 0.5]
        graph.candidate_exploitation = [*graph.candidate_exploitation, 0.5]
    elif how == 'candidate_count':
        graph.candidate_exploration = [*graph.candidate_exploration, 0.5]
    elif how == 'candidate_score':
        graph.candidate_nodes = [*graph.candidate_nodes, 0]
        graph.candidate_poses = [*graph.candidate_poses, pose_msg(camera_pose(np.zeros(3), yaw=0.0))]
        graph.candidate_exploration = [*graph.candidate_exploration, data.draw(BAD_FLOATS)]
        graph.candidate_exploitation = [*graph.candidate_exploitation, 0.5]
    elif how == 'candidate_pose':
        graph.candidate_nodes = [*graph.candidate_nodes, 0]
        zero = Pose()
        zero.orientation.w = 0.0
        graph.candidate_poses = [*graph.candidate_poses, zero]
        graph.candidate_exploration = [*graph.candidate_exploration, 0.5]
        graph.candidate_exploitation = [*graph.candidate_exploitation, 0.5]


CORRUPTIONS = ('feature_count', 'type_count', 'bad_type', 'edge_past_nodes', 'edge_count', 'edge_length', 'position',
               'feature_value', 'robot_node', 'candidate_past_nodes', 'candidate_count', 'candidate_score',
               'candidate_pose')
