"""The decision loop: a robot cornered by ways found blocked backs up along its own trail."""

from __future__ import annotations

import numpy as np
from asr_msgs.msg import EpisodeStatus, TopoGraph
from geometry_msgs.msg import Point, PoseStamped
from std_msgs.msg import Header

from asr_common.geometry import camera_pose
from asr_common.ros_convert import pose_msg
from asr_policy import decision
from asr_policy.loop import End, Move, PolicyLoop
from asr_policy.params import LoopConfig

TRAIL = [np.array([x, 0.0, 1.0]) for x in (-0.6, -0.3, 0.0)]  # ends where the test graph's robot node stands


def graph(step_id: int) -> TopoGraph:
    """Skeleton node 0, candidate 1 off it (seeing unexplored space), the robot 2 joined to node 0 only."""
    positions = [(1.0, 0.0, 1.0), (1.0, 1.0, 1.0), (0.0, 0.0, 1.0)]
    return TopoGraph(
        step_id=step_id, node_positions=[Point(x=x, y=y, z=z) for x, y, z in positions], node_features=[0.0] * 30,
        edge_sources=[0, 0], edge_targets=[1, 2], edge_lengths=[1.0, 1.0], candidate_nodes=[1],
        candidate_poses=[pose_msg(camera_pose(np.array(positions[1]), yaw=1.0))], candidate_exploration=[0.5],
        candidate_exploitation=[0.1], robot_node=2)


def config(retreat_distance: float) -> LoopConfig:
    return LoopConfig(policy='activegs', seed=0, epsilon=0.0, max_stalled=5, completion_share=0.01, step=1.5,
                      transit_heading='travel', retreat_distance=retreat_distance)


def status(*, frames: int, motions: int, outcome: int) -> EpisodeStatus:
    return EpisodeStatus(episode_id='e', frames_used=frames, frame_budget=200, motions=motions,
                         motion=EpisodeStatus.MOTION_IDLE, last_outcome=outcome)


def cornered_loop(retreat_distance: float) -> tuple[PolicyLoop, list]:
    """A loop whose first motion was blocked at its first step, answering its second graph."""
    loop = PolicyLoop(config(retreat_distance), header=Header)
    for position in TRAIL:
        loop.on_pose(PoseStamped(pose=pose_msg(camera_pose(position, yaw=0.0))))
    asked = loop.on_status(status(frames=3, motions=0, outcome=EpisodeStatus.OUTCOME_NONE))
    assert asked[0].request.step_id == 1
    assert any(isinstance(a, Move) for a in loop.on_graph(graph(1), None))
    again = loop.on_status(status(frames=3, motions=1, outcome=EpisodeStatus.OUTCOME_BLOCKED))
    assert again[-1].request.step_id == 2  # blocked at the first step from where the robot stands
    return loop, loop.on_graph(graph(2), None)


def test_a_cornered_robot_backs_up_along_its_trail_and_decides_again() -> None:
    loop, actions = cornered_loop(1.0)
    moves = [a for a in actions if isinstance(a, Move)]
    assert len(moves) == 1 and not any(isinstance(a, End) for a in actions)
    way = [[p.pose.position.x, p.pose.position.y, p.pose.position.z] for p in moves[0].plan.poses]
    assert np.allclose(way, [[-0.3, 0.0, 1.0], [-0.6, 0.0, 1.0]])
    assert len(loop.records) == 1  # the first decision's record is closed; the retreat is none
    for position in way:  # the two frames taken on the way back
        loop.on_pose(PoseStamped(pose=pose_msg(camera_pose(np.array(position), yaw=0.0))))
    after = loop.on_status(status(frames=5, motions=2, outcome=EpisodeStatus.OUTCOME_REACHED))
    assert after[-1].request.step_id == 3


def test_without_a_retreat_a_cornered_episode_ends_with_its_reason() -> None:
    _, actions = cornered_loop(0.0)
    assert isinstance(actions[-1], End) and 'lies behind a path the robot found blocked' in actions[-1].why


def test_the_retreat_goes_back_the_given_distance_and_skips_standing_still() -> None:
    poses = [camera_pose(np.array([x, 0.0, 1.0]), yaw=0.0) for x in (0.0, 0.5, 1.0, 1.0, 1.5)]
    assert [p.position[0] for p in decision.retreat(poses, distance=0.9)] == [1.0, 0.5]
    assert decision.retreat(poses[:1], distance=1.0) == [] and decision.retreat(poses, distance=0.0) == []


class Clock:
    """A clock the test sets (the loop's ``clock``)."""

    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def test_a_malformed_graph_is_dropped_with_its_reason_and_asked_for_again_after_the_timeout() -> None:
    clock = Clock()
    loop = PolicyLoop(config(1.0)._replace(graph_timeout=30.0), header=Header, clock=clock)
    loop.on_pose(PoseStamped(pose=pose_msg(camera_pose(TRAIL[-1], yaw=0.0))))
    asked = loop.on_status(status(frames=1, motions=0, outcome=EpisodeStatus.OUTCOME_NONE))
    assert asked[0].request.step_id == 1
    broken = graph(1)
    broken.edge_targets = [1, 7]  # past the graph's three nodes
    dropped = loop.on_graph(broken, None)
    assert len(dropped) == 1 and 'dropped a malformed graph: its edges point past its 3 nodes' in dropped[0].text
    clock.now = 29.0
    assert loop.on_tick() == []
    clock.now = 31.0
    again = loop.on_tick()
    assert [a.request.step_id for a in again if hasattr(a, 'request')] == [1]  # the same step, once more
    assert loop.on_tick() == []  # not again before another timeout
    assert any(isinstance(a, Move) for a in loop.on_graph(graph(1), None))
    assert loop.on_tick() == []  # nothing is awaited


def test_a_camera_pose_that_is_not_finite_is_dropped() -> None:
    loop = PolicyLoop(config(1.0), header=Header)
    bad = pose_msg(camera_pose(TRAIL[-1], yaw=0.0))
    bad.position.x = float('nan')
    assert 'Dropped a camera pose' in loop.on_pose(PoseStamped(pose=bad))[0].text
    assert loop.pose is None


def partial_graph(step_id: int) -> TopoGraph:
    """What the skeleton sends when scoring failed: the robot alone, no candidate, marked partial."""
    return TopoGraph(step_id=step_id, node_positions=[Point(x=0.0, y=0.0, z=1.0)], node_features=[0.0] * 10,
                     robot_node=0, partial=True, status='scoring failed: no answer within 30 s')


def started_loop(retries: int) -> PolicyLoop:
    loop = PolicyLoop(config(1.0)._replace(partial_retries=retries), header=Header)
    loop.on_pose(PoseStamped(pose=pose_msg(camera_pose(TRAIL[-1], yaw=0.0))))
    assert loop.on_status(status(frames=1, motions=0, outcome=EpisodeStatus.OUTCOME_NONE))[0].request.step_id == 1
    return loop


def test_a_partial_graph_without_viewpoints_is_asked_for_again_before_the_episode_ends() -> None:
    loop = started_loop(2)
    for attempt in (1, 2):
        again = loop.on_graph(partial_graph(1), None)
        assert f'asking again ({attempt} of 2)' in again[0].text and again[-1].request.step_id == 1
    end = loop.on_graph(partial_graph(1), None)
    assert isinstance(end[-1], End) and 'no answer within 30 s' in end[-1].why and not end[-1].terminal


def test_after_a_full_graph_a_later_partial_one_has_its_retries_again() -> None:
    loop = started_loop(1)
    assert loop.on_graph(partial_graph(1), None)[-1].request.step_id == 1
    assert any(isinstance(a, Move) for a in loop.on_graph(graph(1), None))  # the second answer is a full graph
    loop.on_pose(PoseStamped(pose=pose_msg(camera_pose(np.array([1.0, 1.0, 1.0]), yaw=1.0))))
    assert loop.on_status(status(frames=2, motions=1, outcome=EpisodeStatus.OUTCOME_REACHED))[-1].request.step_id == 2
    assert loop.on_graph(partial_graph(2), None)[-1].request.step_id == 2
    assert isinstance(loop.on_graph(partial_graph(2), None)[-1], End)
