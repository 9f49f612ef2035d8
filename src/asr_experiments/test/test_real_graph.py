"""Every policy chooses a reachable candidate of a real graph: the first graph of a short headless episode."""

from __future__ import annotations

import numpy as np

from asr_experiments.episode_bag import NoBag
from asr_experiments.headless import load_settings, run_episode
from asr_policy.decision import bev_array, graph_observation
from asr_policy.policies import PolicyName, make_policy

TINY = ['profile:=reduced', 'sim_bridge:scene:=two_room', 'sim_bridge:width:=32', 'sim_bridge:height:=32',
        'sim_bridge:frame_budget:=3', 'mapping:scoring_width:=8', 'mapping:scoring_height:=8']


class Keep(NoBag):
    """A sink that keeps the messages of some topics."""

    def __init__(self, *topics: str) -> None:
        self.kept: dict[str, list] = {topic: [] for topic in topics}

    def write(self, topic: str, stamp_ns: int, msg: object) -> None:
        if topic in self.kept:
            self.kept[topic].append(msg)


def test_every_policy_chooses_a_reachable_candidate_of_a_real_graph() -> None:
    sink = Keep('/graph', '/bev')
    run_episode(load_settings(TINY), sink=sink)
    graph, bev = sink.kept['/graph'][0], sink.kept['/bev'][0]
    assert not graph.partial and len(graph.candidate_nodes) > 0, graph.status
    seen = graph_observation(graph, bev_array(bev))
    assert seen.bev.shape == (len(bev.channels), bev.height, bev.width)
    assert (seen.exploration > 0).any()  # the expert has utility to work with
    for name in PolicyName:
        choice = make_policy(name.value).choose(seen, rng=np.random.default_rng(0))
        assert choice.candidate >= 0 and np.isfinite(choice.path_length), name
        assert choice.node == seen.candidate_nodes[choice.candidate]
