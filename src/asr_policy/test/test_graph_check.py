"""A TopoGraph is checked before a policy sees it: fuzzed graphs are refused with a GraphError, or decided on.

Property-based (hypothesis, derandomized): whatever one corruption does to a valid graph, the
check raises GraphError and nothing else, and every graph it passes goes through the
decision without an exception and gives a finite goal.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from asr_msgs.msg import TopoGraph
from hypothesis import given
from hypothesis import strategies as st

from asr_common.geometry import camera_pose
from asr_common.ros_convert import pose_msg
from asr_policy import decision
from asr_policy.graph_check import GraphError, check_graph
from asr_policy.policies import ActiveGsPolicy

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / 'test' / 'support'))
from graph_fuzz import CORRUPTIONS, FUZZ, corrupt, valid_graphs  # noqa: E402


@FUZZ
@given(graph=valid_graphs())
def test_a_valid_graph_passes_and_is_decided_on(graph: TopoGraph) -> None:
    check_graph(graph)
    robot = graph.node_positions[graph.robot_node]
    here = pose_msg(camera_pose(np.array([robot.x, robot.y, robot.z]), yaw=0.0))
    chosen = decision.decide(graph, here, policy=ActiveGsPolicy(), rng=np.random.default_rng(0))
    if chosen.ending is None:
        assert np.all(np.isfinite([[p.position[0], p.position[1], p.position[2]] for p in chosen.waypoints]))


@FUZZ
@given(graph=valid_graphs(), how=st.sampled_from(CORRUPTIONS), data=st.data())
def test_a_corrupted_graph_is_refused_with_one_sentence(graph: TopoGraph, how: str, data) -> None:
    corrupt(graph, how, data)
    with pytest.raises(GraphError) as refused:
        check_graph(graph)
    assert str(refused.value) and '\n' not in str(refused.value)


def test_an_empty_graph_is_valid() -> None:
    check_graph(TopoGraph(partial=True, status='the map is empty'))
