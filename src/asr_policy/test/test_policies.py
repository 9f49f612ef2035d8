"""Policies, paths on the graph and the reward on small hand-made graphs."""

from __future__ import annotations

import subprocess

import numpy as np
import pytest

from asr_policy.choice import Observation
from asr_policy.paths import path_to, reach_from
from asr_policy.policies import (
    ActiveGsPolicy,
    FisherRfPolicy,
    GraphKindError,
    NearestFrontierPolicy,
    PathTerm,
    RandomPolicy,
    check_information_gain,
    make_policy,
)
from asr_policy.rewards import reward


def line_graph(exploration, exploitation, frontiers, *, cut: bool = False) -> Observation:
    """Robot (node 0) - skeleton 1 - skeleton 2 - skeleton 3, candidates 4, 5, 6 hanging off 1, 2, 3."""
    positions = np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0], [1, 1, 0], [2, 1, 0], [3, 1, 0]])
    edges = [[0, 1], [1, 2], [1, 4], [2, 5], [3, 6]] + ([] if cut else [[2, 3]])
    lengths = [1.0, 1.0, 1.0, 1.0, 1.0] + ([] if cut else [1.0])
    return Observation(positions, np.zeros((7, 10)), np.array(edges), np.array(lengths), np.array([4, 5, 6]),
                       np.array(exploration, float), np.array(exploitation, float), np.array(frontiers, float), 0)


def test_dijkstra_paths_follow_edge_lengths() -> None:
    edges = np.array([[0, 1], [1, 2], [0, 2]])
    reach = reach_from(0, 3, edges, np.array([1.0, 1.0, 5.0]))
    assert reach.distances.tolist() == [0.0, 1.0, 2.0]
    assert path_to(reach, 2) == [0, 1, 2]
    assert path_to(reach_from(0, 4, edges, np.array([1.0, 1.0, 5.0])), 3) == []  # node 3 is not connected


def test_activegs_trades_utility_against_path_length_as_the_reference_says() -> None:
    observation = line_graph([0.010, 0.012, 0.0], [0.1, 0.1, 0.5], [1, 1, 0])
    choice = ActiveGsPolicy().choose(observation, rng=np.random.default_rng(0))
    utility = 1000 * observation.exploration + observation.exploitation
    lengths = np.array([2.0, 3.0, 4.0])
    expected = utility / utility.sum() - 0.5 * lengths / lengths.sum()
    assert choice.scores == pytest.approx(expected)
    assert choice.candidate == int(np.argmax(expected)) and choice.path_length == lengths[choice.candidate]


def test_unreachable_candidates_are_never_chosen() -> None:
    observation = line_graph([0.0, 0.0, 0.9], [0.0, 0.0, 0.9], [0, 0, 1], cut=True)
    for policy in (ActiveGsPolicy(), NearestFrontierPolicy(), RandomPolicy()):
        choice = policy.choose(observation, rng=np.random.default_rng(1))
        assert choice.candidate in (0, 1) and choice.scores[2] == -np.inf


def test_zero_utility_picks_a_random_reachable_candidate() -> None:
    observation = line_graph([0, 0, 0], [0, 0, 0], [0, 0, 0])
    picks = {ActiveGsPolicy().choose(observation, rng=np.random.default_rng(seed)).candidate for seed in range(20)}
    assert picks == {0, 1, 2}


def test_nearest_frontier_prefers_the_nearest_candidate_that_sees_a_frontier() -> None:
    observation = line_graph([0, 0, 0], [0, 0, 0], [0, 1, 1])
    assert NearestFrontierPolicy().choose(observation, rng=np.random.default_rng(0)).candidate == 1
    none_see = line_graph([0, 0, 0], [0, 0, 0], [0, 0, 0])
    assert NearestFrontierPolicy().choose(none_see, rng=np.random.default_rng(0)).candidate == 0


def test_no_candidates_means_no_choice() -> None:
    empty = line_graph([], [], [])._replace(candidate_nodes=np.zeros(0, np.int64))
    for name in ('activegs', 'nearest_frontier', 'random'):
        assert make_policy(name).choose(empty, rng=np.random.default_rng(0)).candidate == -1
    with pytest.raises(ValueError, match="Unknown policy 'greedy'"):
        make_policy('greedy')


def test_reward_follows_equation_one() -> None:
    assert reward(travel_cost=2.5, complete=False).reward == -2.5
    final = reward(travel_cost=2.5, complete=True)
    assert final.reward == 97.5 and final.terminal and final.terminal_bonus == 100.0


def test_the_normalised_utility_weighs_the_path_less_as_far_candidates_join() -> None:
    """ActiveGS's normalisation on large maps: U / sum U - 0.5 L / sum L depends on the candidate set.

    Near candidate 4 (2 m) and a better but farther one (5, 3 m): alone, the near one wins. A
    far candidate that sees nothing (6, 4 m) adds to sum L, not to sum U, and the choice turns
    to the farther, better one: the more far candidates a large map offers, the less a metre costs.
    """
    rng = np.random.default_rng(0)
    alone = line_graph([0.010, 0.012, 0.0], [0.0, 0.0, 0.0], [1, 1, 0], cut=True)  # 6 unreachable
    assert ActiveGsPolicy().choose(alone, rng=rng).candidate == 0
    joined = line_graph([0.010, 0.012, 0.0], [0.0, 0.0, 0.0], [1, 1, 0])
    assert ActiveGsPolicy().choose(joined, rng=rng).candidate == 1


def test_the_rate_term_weighs_a_trip_by_the_frames_it_takes_whatever_the_other_candidates() -> None:
    """``path_term`` RATE scores U / (1 + L / step): the far candidate that sees nothing does not
    turn the choice (the case above), and one that sees much is worth its frames."""
    rng = np.random.default_rng(0)
    policy = ActiveGsPolicy(path_term=PathTerm.RATE, step=0.3)
    alone = line_graph([0.010, 0.012, 0.0], [0.0, 0.0, 0.0], [1, 1, 0], cut=True)
    joined = line_graph([0.010, 0.012, 0.0], [0.0, 0.0, 0.0], [1, 1, 0])
    assert policy.choose(alone, rng=rng).candidate == 0
    choice = policy.choose(joined, rng=rng)
    per_frame = np.array([10.0 / (1 + 2 / 0.3), 12.0 / (1 + 3 / 0.3), 0.0])
    assert choice.candidate == 0 and choice.scores == pytest.approx(per_frame / per_frame.sum())
    worth_it = line_graph([0.0005, 0.0, 0.3], [0.0, 0.0, 0.0], [1, 0, 1])  # little near, much 4 m away
    assert policy.choose(worth_it, rng=rng).candidate == 2
    with pytest.raises(ValueError, match="Unknown path term 'metres'"):
        make_policy('activegs', path_term='metres')


@pytest.mark.parametrize(('bad', 'sentence'), [
    ('path_term:=metres', "Unknown path term 'metres'; choose one of sum, rate."),
    ('policy:=greedy', "Unknown policy 'greedy'; choose one of"),
    ('epsilon:=3.0', 'The exploration noise must lie in [0, 1], not 3.0.'),
])
def test_a_bad_policy_parameter_stops_the_node_with_one_sentence(bad: str, sentence: str) -> None:
    node = subprocess.run(['policy', '--ros-args', '-p', bad], capture_output=True, text=True, timeout=120,
                          check=False)
    fatal = [line for line in (node.stdout + node.stderr).splitlines() if 'FATAL' in line]
    assert node.returncode == 2 and len(fatal) == 1 and sentence in fatal[0], node.stderr


def test_fisherrf_trades_the_information_gain_against_path_length_as_the_expert_does() -> None:
    observation = line_graph([0.5, 0.0, 0.0], [0.0, 0.0, 0.0], [1, 0, 0])._replace(
        information_gain=np.array([10.0, 45.0, 45.0]))
    choice = FisherRfPolicy().choose(observation, rng=np.random.default_rng(0))
    lengths = np.array([2.0, 3.0, 4.0])
    expected = observation.information_gain / 100.0 - 0.5 * lengths / lengths.sum()
    assert choice.scores == pytest.approx(expected)
    assert choice.candidate == 1  # the nearer of two equal gains (the expert: candidate 0, which sees unknown space)
    cut = line_graph([0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0, 0, 0], cut=True)._replace(
        information_gain=np.array([1.0, 1.0, 99.0]))
    assert FisherRfPolicy().choose(cut, rng=np.random.default_rng(0)).candidate in (0, 1)  # 6 is unreachable


def test_fisherrf_refuses_graphs_without_the_information_gain_in_one_sentence() -> None:
    policy = make_policy('fisherrf', epsilon=0.2)  # the exploration noise keeps what the policy needs
    check_information_gain(policy, carried=True)
    check_information_gain(make_policy('activegs'), carried=False)
    with pytest.raises(GraphKindError, match='set skeleton:information_gain:=true'):
        check_information_gain(policy, carried=False)
