"""The node layout the skeleton writes and the policy reads is the one asr_msgs/TopoGraph declares."""

from __future__ import annotations

from asr_msgs.msg import TopoGraph

from asr_common.graph_layout import FEATURE_DIM, FEATURES, Feature, NodeType


def test_the_layout_matches_the_message_constants() -> None:
    assert FEATURE_DIM == len(FEATURES) == TopoGraph.FEATURE_DIM
    assert [NodeType.SKELETON, NodeType.VIEWPOINT, NodeType.ROBOT] == [
        TopoGraph.NODE_SKELETON, TopoGraph.NODE_VIEWPOINT, TopoGraph.NODE_ROBOT]
    assert Feature.FRONTIERS == FEATURES.index('frontiers') == 7 and Feature.X == 0
