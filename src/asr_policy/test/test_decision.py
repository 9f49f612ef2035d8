"""One decision at message level: completion, blocked ways, the path handed to the bridge, the episode's end."""

from __future__ import annotations

import numpy as np
import pytest
from asr_msgs.msg import EpisodeStatus, TopoGraph
from geometry_msgs.msg import Point

from asr_common.geometry import camera_pose
from asr_common.ros_convert import pose_msg
from asr_policy import avoidance, decision
from asr_policy.policies import ActiveGsPolicy, RandomPolicy, WithExplorationNoise, make_policy

RNG = np.random.default_rng(0)
ROBOT = camera_pose(np.array([0.0, 0.0, 1.0]), yaw=0.0)


def graph(exploration=(0.2, 0.5), *, partial: bool = False, cut: bool = False) -> TopoGraph:
    """Skeleton 0 - 1 - 2 in a row, candidates 3 (off 1) and 4 (off 2), the robot 5 joined to 0."""
    positions = [(1, 0, 1), (2, 0, 1), (3, 0, 1), (2, 1, 1), (3, 1, 1), (0, 0, 1)]
    edges = [(0, 1), (1, 3), (2, 4), (0, 5)] + ([] if cut else [(1, 2)])
    return TopoGraph(
        node_positions=[Point(x=float(x), y=float(y), z=float(z)) for x, y, z in positions],
        node_features=[0.0] * 60, edge_sources=[a for a, _ in edges], edge_targets=[b for _, b in edges],
        edge_lengths=[1.0] * len(edges), candidate_nodes=[3, 4],
        candidate_poses=[pose_msg(camera_pose(np.array(positions[k], float), yaw=1.0)) for k in (3, 4)],
        candidate_exploration=list(exploration), candidate_exploitation=[0.1, 0.1], robot_node=5, partial=partial,
        status='the robot pose is not connected' if partial else '')


def test_the_path_runs_along_the_graph_and_ends_on_the_chosen_pose() -> None:
    chosen = decision.decide(graph(), pose_msg(ROBOT), policy=ActiveGsPolicy(), rng=RNG)
    assert not chosen.ending and chosen.choice.candidate in (0, 1)
    positions = [w.position.tolist() for w in chosen.waypoints]
    expected = [[1, 0, 1], [2, 0, 1]] + ([[3, 0, 1], [3, 1, 1]] if chosen.choice.candidate == 1 else [[2, 1, 1]])
    assert positions == expected
    assert np.allclose(chosen.waypoints[-1].rotation, chosen.goal.rotation)
    plan, goal = decision.motion_messages(chosen, decision.Header(frame_id='map'))
    assert len(plan.poses) == len(chosen.waypoints) and goal.pose == plan.poses[-1].pose


def test_no_candidate_seeing_unexplored_space_completes_the_reconstruction() -> None:
    chosen = decision.decide(graph((0.0, 0.005)), pose_msg(ROBOT), policy=ActiveGsPolicy(), rng=RNG,
                             completion_share=0.01)
    assert chosen.terminal and 'complete' in chosen.ending and chosen.goal is None


def test_a_partial_or_empty_graph_ends_the_episode_without_the_bonus() -> None:
    partial = decision.decide(graph((0.0, 0.0), partial=True), pose_msg(ROBOT), policy=ActiveGsPolicy(), rng=RNG)
    assert partial.ending and not partial.terminal and 'not connected' in partial.ending
    empty = decision.decide(TopoGraph(partial=True, status='no map'), pose_msg(ROBOT), policy=ActiveGsPolicy(), rng=RNG)
    assert 'empty' in empty.ending and not empty.terminal


def test_an_unreachable_viewpoint_does_not_keep_the_episode_going() -> None:
    chosen = decision.decide(graph((0.0, 0.9), cut=True), pose_msg(ROBOT), policy=ActiveGsPolicy(), rng=RNG)
    assert chosen.terminal  # candidate 1 sees unexplored space but lies in another component


def test_blocked_segments_are_avoided_and_are_not_completion() -> None:
    start = ROBOT.position
    blocked = [(np.array([1.0, 0, 1]), np.array([2.0, 0, 1]))]  # given in the other direction than the edge
    chosen = decision.decide(graph(), pose_msg(ROBOT), policy=ActiveGsPolicy(), rng=RNG, blocked=blocked)
    assert chosen.ending and not chosen.terminal and 'blocked' in chosen.ending
    seen = avoidance.without_segments(decision.graph_observation(graph()), [(start, np.array([1.0, 0, 1]))])
    assert len(seen.edges) == 4 and not any(set(e) == {0, 5} for e in seen.edges.tolist())


def test_a_blocked_first_step_closes_every_way_that_sets_off_in_about_its_direction() -> None:
    linked = graph()
    linked.edge_sources, linked.edge_targets = [*linked.edge_sources, 5, 5], [*linked.edge_targets, 3, 4]
    linked.edge_lengths = [*linked.edge_lengths, 2.2, 3.2]  # straight to candidate 3 (27 deg off +x) and 4 (18 deg)
    start = ROBOT.position
    seen = avoidance.without_headings(decision.graph_observation(linked), [(start, start + [0.3, 0.0, 0.0])])
    assert not any(5 in e for e in seen.edges.tolist())  # all three ways set off within 30 degrees of +x
    aside = avoidance.without_headings(decision.graph_observation(linked), [(start, start + [0.0, 0.3, 0.0])])
    assert len(aside.edges) == len(linked.edge_sources)  # blocked towards +y: nothing sets off that way
    elsewhere = avoidance.without_headings(decision.graph_observation(linked), [(start + 1.0, start + [1.3, 1, 1])])
    assert len(elsewhere.edges) == len(linked.edge_sources)  # a step blocked from another place says nothing here
    chosen = decision.decide(linked, pose_msg(ROBOT), policy=ActiveGsPolicy(), rng=RNG,
                             blocked=[(start, start + [0.3, 0.0, 0.0])])
    assert chosen.ending and 'blocked' in chosen.ending and not chosen.terminal


def status(*, frames: int, outcome: int, budget: int = 200, message: str = '') -> EpisodeStatus:
    return EpisodeStatus(frames_used=frames, frame_budget=budget, last_outcome=outcome, message=message)


def test_after_a_motion_the_loop_remembers_blocked_ways_until_the_robot_moves() -> None:
    chosen = decision.decide(graph(), pose_msg(ROBOT), policy=ActiveGsPolicy(), rng=RNG)
    start = ROBOT.position
    args = dict(start=start, frames_at_goal=10, max_stalled=3, step=1.5)
    blocked = decision.after_motion(status(frames=10, outcome=EpisodeStatus.OUTCOME_BLOCKED), chosen, stalled=0,
                                    blocked=[], **args)
    assert blocked.stalled == 1 and not blocked.ending
    assert [(a.tolist(), b.tolist()) for a, b in blocked.blocked] == [([0, 0, 1], [1, 0, 1]), ([1, 0, 1], [2, 0, 1])]
    rejected = decision.after_motion(status(frames=10, outcome=EpisodeStatus.OUTCOME_REJECTED), chosen, stalled=1,
                                     blocked=blocked.blocked, **args)
    assert rejected.stalled == 2 and np.allclose(rejected.blocked[-1][1], chosen.goal.position)
    stuck = decision.after_motion(status(frames=10, outcome=EpisodeStatus.OUTCOME_BLOCKED, message='m'), chosen,
                                  stalled=2, blocked=rejected.blocked, **args)
    assert '3 goals in a row took no frame (last: m)' == stuck.ending
    moved = decision.after_motion(status(frames=14, outcome=EpisodeStatus.OUTCOME_REACHED), chosen, stalled=2,
                                  blocked=rejected.blocked, **args)
    assert moved == decision.AfterMotion(0, [], avoidance.Avoided(), '')
    spent = decision.after_motion(status(frames=200, outcome=EpisodeStatus.OUTCOME_BUDGET), chosen, stalled=0,
                                  blocked=[], **args)
    assert 'budget of 200 frames' in spent.ending


def test_a_goal_or_segment_the_robot_was_blocked_at_is_not_offered_again() -> None:
    chosen = decision.decide(graph((0.0, 0.5)), pose_msg(ROBOT), policy=ActiveGsPolicy(), rng=RNG)
    assert chosen.choice.candidate == 1
    args = dict(start=ROBOT.position, frames_at_goal=10, max_stalled=3, step=0.3, blocked=[], stalled=0)
    halfway = decision.after_motion(status(frames=12, outcome=EpisodeStatus.OUTCOME_BLOCKED), chosen, **args)
    assert [g.tolist() for g in halfway.avoided.goals] == [chosen.goal.position.tolist()] and not halfway.blocked
    reached = decision.after_motion(status(frames=12, outcome=EpisodeStatus.OUTCOME_REACHED), chosen,
                                    avoided=halfway.avoided, **args)
    assert len(reached.avoided.goals) == 1  # kept for the whole episode
    stopped = decision.after_motion(status(frames=12, outcome=EpisodeStatus.OUTCOME_BLOCKED), chosen,
                                    here=np.array([2.5, 0.0, 1.0]), **args)
    assert [(a.tolist(), b.tolist()) for a, b in stopped.avoided.segments] == [([2, 0, 1], [3, 0, 1])]
    edge_only = avoidance.Avoided(segments=stopped.avoided.segments)
    around = decision.decide(graph((0.3, 0.5)), pose_msg(ROBOT), policy=ActiveGsPolicy(), rng=RNG, avoided=edge_only)
    assert around.choice.candidate == 0  # candidate 1 lies behind the segment it was blocked on
    only_goals = avoidance.Avoided(goals=halfway.avoided.goals)
    again = decision.decide(graph((0.3, 0.5)), pose_msg(ROBOT), policy=ActiveGsPolicy(), rng=RNG, avoided=only_goals)
    assert again.choice.candidate == 0
    only = decision.decide(graph((0.0, 0.5)), pose_msg(ROBOT), policy=ActiveGsPolicy(), rng=RNG, avoided=only_goals)
    assert only.choice.candidate == 1  # the only viewpoint left: tried again rather than ending the episode


def test_the_record_carries_eq_1_once_closed() -> None:
    topo = graph()
    topo.graph_time, topo.scoring_time = 0.2, 0.3
    chosen = decision.decide(topo, pose_msg(ROBOT), policy=ActiveGsPolicy(), rng=RNG)
    record = decision.open_record(chosen, topo, header=decision.Header(), episode_id='e', step_id=3, policy='activegs',
                                  decision_time=0.5, selection_time=0.01)
    assert (record.graph_time, record.scoring_time, record.selection_time) == (0.2, 0.3, 0.01)
    closed = decision.close_record(record, travel_cost=2.5, complete=True)
    assert (closed.reward, closed.terminal, closed.terminal_bonus) == (-2.5 + 100.0, True, 100.0)
    assert closed.step_id == 3 and closed.chosen_candidate == chosen.choice.candidate


def test_exploration_noise_takes_random_candidates_at_its_rate() -> None:
    seen = decision.graph_observation(graph((0.9, 0.0)))
    assert isinstance(make_policy('activegs', epsilon=0.3), WithExplorationNoise)
    with pytest.raises(ValueError, match=r'\[0, 1\]'):
        make_policy('activegs', epsilon=1.5)
    noisy, rng = WithExplorationNoise(ActiveGsPolicy(), 0.3), np.random.default_rng(1)
    picks = [noisy.choose(seen, rng=rng).candidate for _ in range(2000)]
    assert np.mean(np.array(picks) == 1) == pytest.approx(0.15, abs=0.03)  # half the random picks
    assert WithExplorationNoise(RandomPolicy(), 0.0).name == 'random'


def test_on_the_way_the_camera_looks_along_the_path_or_holds_the_goals_view() -> None:
    goal = camera_pose(np.array([3.0, 1.0, 1.0]), yaw=2.5, pitch=0.3)
    points = np.array([[1.0, 0.0, 1.0], [2.0, 0.0, 1.0], [3.0, 0.0, 1.0]])
    travel = decision.transit_poses(points, goal, transit=decision.Transit.TRAVEL)
    assert [p.position.tolist() for p in travel] == points.tolist()
    assert np.allclose([p.forward for p in travel], [[1, 0, 0], [1, 0, 0], [0, 1, 0]])  # level, toward the next point
    held = decision.transit_poses(points, goal, transit=decision.Transit.GOAL)
    assert all(np.allclose(p.rotation, goal.rotation) for p in held)
    chosen = decision.decide(graph(), pose_msg(ROBOT), policy=ActiveGsPolicy(), rng=RNG, transit=decision.Transit.GOAL)
    assert all(np.allclose(w.rotation, chosen.goal.rotation) for w in chosen.waypoints)


def test_on_the_way_the_camera_can_take_the_view_of_a_candidate_that_sees_unexplored_space() -> None:
    goal = camera_pose(np.array([3.0, 1.0, 1.0]), yaw=2.5)
    points = np.array([[1.0, 0.0, 1.0], [2.0, 0.0, 1.0]])
    views = [camera_pose(np.array([0.6, 0.5, 1.0]), yaw=-1.5), camera_pose(np.array([1.0, 0.3, 1.0]), yaw=2.0),
             camera_pose(np.array([2.1, 0.2, 1.0]), yaw=3.0)]
    lookouts = decision.Lookouts(views, np.array([0.6, 0.4, 0.1]))
    poses = decision.transit_poses(points, goal, transit=decision.Transit.LOOKOUT, lookouts=lookouts)
    assert np.allclose(poses[0].rotation, views[0].rotation)  # the nearby view that sees the most
    assert np.allclose(poses[1].forward, [0.5**0.5, 0.5**0.5, 0])  # the view near it sees too little: travels on
    assert [p.position.tolist() for p in poses] == points.tolist()


def test_a_place_a_step_was_blocked_at_closes_every_edge_near_it_while_another_viewpoint_is_left() -> None:
    waypoints = [camera_pose(np.array(p, float), yaw=0.0) for p in ((1, 0, 1), (1, 1, 1))]
    place = avoidance.blocked_place(np.array([0.0, 0, 1]), waypoints, np.array([0.9, 0.02, 1]), step=0.3)
    assert np.allclose(place, [1.0, 0.2, 1.0])  # around the corner, 0.3 m on along the path
    assert np.allclose(avoidance.blocked_place(np.array([0.0, 0, 1]), waypoints, np.array([1.0, 0.9, 1]), step=0.3),
                       [1.0, 1.0, 1.0])  # a step past the goal ends on it
    near_edge = avoidance.Avoided(places=[np.array([2.5, 0.1, 1.0])])  # beside skeleton edge 1 - 2
    around = decision.decide(graph((0.3, 0.5)), pose_msg(ROBOT), policy=ActiveGsPolicy(), rng=RNG, avoided=near_edge)
    assert around.choice.candidate == 0  # candidate 1 lies beyond the place
    far = decision.decide(graph((0.3, 0.5)), pose_msg(ROBOT), policy=ActiveGsPolicy(), rng=RNG, avoided=near_edge,
                          blocked_radius=0.05)
    assert far.choice.candidate == 1
    only = decision.decide(graph((0.0, 0.5)), pose_msg(ROBOT), policy=ActiveGsPolicy(), rng=RNG, avoided=near_edge)
    assert only.choice.candidate == 1  # no other viewpoint: the place is tried again


def test_a_blocked_motion_leaves_the_place_its_step_would_have_reached() -> None:
    chosen = decision.decide(graph(), pose_msg(ROBOT), policy=ActiveGsPolicy(), rng=RNG)
    args = dict(start=ROBOT.position, frames_at_goal=10, max_stalled=3, step=0.3, blocked=[], stalled=0)
    at_once = decision.after_motion(status(frames=10, outcome=EpisodeStatus.OUTCOME_BLOCKED), chosen, **args)
    assert [p.tolist() for p in at_once.avoided.places] == [[0.3, 0.0, 1.0]]
    later = decision.after_motion(status(frames=18, outcome=EpisodeStatus.OUTCOME_BLOCKED), chosen,
                                  here=np.array([1.6, 0.0, 1.0]), avoided=at_once.avoided, **args)
    assert np.allclose(later.avoided.places[-1], [1.9, 0.0, 1.0]) and len(later.avoided.places) == 2
    reached = decision.after_motion(status(frames=18, outcome=EpisodeStatus.OUTCOME_REACHED), chosen,
                                    here=np.array([1.6, 0.0, 1.0]), avoided=later.avoided, **args)
    assert len(reached.avoided.places) == 2  # kept for the whole episode
