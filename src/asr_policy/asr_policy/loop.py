"""The policy node's decision loop without ROS: the one copy the node and the headless runner drive.

Fed the bridge's episode status, the camera poses and the skeleton's graphs (with
their BEVs), it says what to do, as a list of actions: ask for a graph, move along a
plan, publish a decision record, end the episode, or log a line. It is synchronised
by step ids and frame counts: a request goes out once the bridge is idle after a motion
and the pose of its latest frame has come. Time enters once: a request whose graph has
not come within ``graph_timeout`` (lost, or dropped as malformed) is sent again on a tick,
and one whose partial graph (scoring down or late) offers no viewpoint is sent again
``partial_retries`` times before the episode ends there.
"""

from __future__ import annotations

import time
from enum import Enum
from typing import Callable, NamedTuple

import numpy as np
from asr_msgs.msg import DecisionRecord, DecisionRequest, EpisodeStatus, TopoGraph
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from std_msgs.msg import Header

from asr_common import logs
from asr_common.geometry import Pose
from asr_common.logs import LogLine
from asr_common.ros_convert import pose_from_msg
from asr_policy import avoidance, decision
from asr_policy.choice import Policy
from asr_policy.graph_check import GraphError, check_graph
from asr_policy.params import LoopConfig
from asr_policy.policies import check_graph_kind, check_information_gain, make_policy

MAX_RETREATS = 3  # retreats in a row without a decision before a cornered episode ends


class Waiting(Enum):
    """What the loop waits for next."""

    START = 'the bridge and a first pose'
    GRAPH = 'the graph of its request'
    MOTION = 'the end of the motion'
    DONE = 'nothing: the episode is over'


class Ask(NamedTuple):
    """Publish a decision request."""

    request: DecisionRequest


class Move(NamedTuple):
    """Publish the plan (which the bridge follows) and the goal alone."""

    plan: Path
    goal: PoseStamped


class Record(NamedTuple):
    """Publish a decision's record, now that its next state is known."""

    record: DecisionRecord


class End(NamedTuple):
    """The episode is over: why, whether it is the paper's terminal state, the frames the map must hold."""

    why: str
    terminal: bool
    frames_used: int


Action = Ask | Move | Record | End | LogLine


def policy_of(config: LoopConfig) -> Policy:
    """The policy ``config`` names, made now: a bad name, model file or graph kind is refused before the loop runs."""
    policy = make_policy(config.policy, epsilon=config.epsilon, checkpoint=config.checkpoint, device=config.device,
                         path_term=config.path_term, step=config.step)
    check_graph_kind(policy, config.graph_kind)
    return policy


def camera_pose_problem(msg: PoseStamped) -> str:
    """Why a camera pose cannot be used ('' when it can): not a rotation, or not a finite position."""
    try:
        pose = pose_from_msg(msg.pose)
    except ValueError as exc:
        return str(exc)
    return '' if np.all(np.isfinite(pose.position)) else 'its position is NaN or infinite'


class PolicyLoop:
    """The loop's state: step, what it waits for, the open record and the ways found blocked."""

    def __init__(self, config: LoopConfig, *, header: Callable[[], Header],
                 clock: Callable[[], float] = time.perf_counter, policy: Policy | None = None) -> None:
        """``policy``: one already made of ``config`` (the headless runner checks it before the episode)."""
        self.config = config
        self.policy = policy if policy is not None else policy_of(config)
        self.rng = np.random.default_rng(config.seed)
        self._header, self._clock = header, clock
        self.status: EpisodeStatus | None = None
        self.pose = None
        self.step = 0
        self.waiting = Waiting.START
        self.records: list[DecisionRecord] = []
        self._poses_seen = 0
        self._motions_sent = 0
        self._requested_at = self._asked_at = 0.0
        self._path_at_goal = 0.0
        self._frames_at_goal = 0
        self._stalled = 0
        self._blocked: list[avoidance.Segment] = []
        self._avoided = avoidance.Avoided()
        self._decision: decision.Decision | None = None
        self._start: np.ndarray | None = None
        self._open: DecisionRecord | None = None
        self._trail: list[Pose] = []  # the camera pose of every frame, oldest first
        self._retreats = 0
        self._partial_retries = 0  # requests sent again for the current step after a partial graph

    def on_pose(self, msg: PoseStamped) -> list[Action]:
        problem = camera_pose_problem(msg)
        if problem:
            return [logs.error(f'Dropped a camera pose: {problem}')]
        pose = pose_from_msg(msg.pose)
        self.pose = msg.pose
        self._poses_seen += 1
        self._trail.append(pose)
        return self._advance()

    def on_status(self, msg: EpisodeStatus) -> list[Action]:
        self.status = msg
        return self._advance()

    def _advance(self) -> list[Action]:
        if self.status is None or self.pose is None or self.waiting is Waiting.DONE:
            return []
        if self._poses_seen < self.status.frames_used:
            return []  # the pose of the latest frame is still on its way: the request must carry it
        status = self.status
        if self.waiting is Waiting.START:
            return self._ask()
        if status.motion == EpisodeStatus.MOTION_IDLE and status.frames_used >= status.frame_budget > 0:
            # Live, this is the end of the last motion; in a replay the recorded budget may run out
            # while a graph or a motion of ours is still awaited, and no later status will come.
            return self._end(terminal=False, why=f'the frame budget of {status.frame_budget} frames is spent')
        if self.waiting is not Waiting.MOTION or not self._motion_over(status):
            return []
        actions: list[Action] = []
        if status.last_outcome != EpisodeStatus.OUTCOME_REACHED:
            actions.append(logs.warning(f'Step {self.step}: the goal ended {status.message}'))
        verdict = decision.after_motion(status, self._decision, start=self._start, frames_at_goal=self._frames_at_goal,
                                        stalled=self._stalled, blocked=self._blocked,
                                        max_stalled=self.config.max_stalled, step=self.config.step,
                                        here=pose_from_msg(self.pose).position, avoided=self._avoided)
        self._stalled, self._blocked, self._avoided = verdict.stalled, verdict.blocked, verdict.avoided
        return actions + (self._end(terminal=False, why=verdict.ending) if verdict.ending else self._ask())

    def _motion_over(self, status: EpisodeStatus) -> bool:
        return (status.motions >= self._motions_sent and status.motion == EpisodeStatus.MOTION_IDLE
                and status.last_outcome != EpisodeStatus.OUTCOME_NONE and status.frames_used >= self._frames_at_goal)

    def _ask(self) -> list[Action]:
        self.step += 1
        self.waiting = Waiting.GRAPH
        self._requested_at = self._asked_at = self._clock()
        return [self._request()]

    def _request(self) -> Ask:
        return Ask(DecisionRequest(header=self._header(), episode_id=self.status.episode_id, step_id=self.step,
                                   frames_required=self.status.frames_used, robot_pose=self.pose))

    def on_tick(self) -> list[Action]:
        """The pending request once more when its graph has not come within ``graph_timeout`` seconds."""
        timeout = self.config.graph_timeout
        if self.waiting is not Waiting.GRAPH or timeout <= 0 or self._clock() - self._asked_at < timeout:
            return []
        self._asked_at = self._clock()
        return [logs.warning(f'Step {self.step}: no usable graph within {timeout:g} s; asking again'), self._request()]

    def on_graph(self, graph: TopoGraph, bev: np.ndarray | None) -> list[Action]:
        """Decide on the graph of the pending request (others are stale and ignored); ``bev`` as decision.bev_array.

        GraphKindError (a ConfigError: the node stops with exit code 2) for a graph of another kind than the one
        a learned policy was trained on, or without the information gain the fisherrf policy scores by.
        """
        if self.waiting is not Waiting.GRAPH or graph.step_id != self.step:
            return []
        if graph.episode_id and graph.episode_id != self.status.episode_id:
            return [logs.warning(f"Step {self.step}: dropped a graph of episode '{graph.episode_id}', "
                                 f"not '{self.status.episode_id}'")]
        try:
            check_graph(graph)
        except GraphError as exc:
            return [logs.error(f'Step {self.step}: dropped a malformed graph: {exc}')]
        check_graph_kind(self.policy, graph.graph_kind)  # a skeleton whose graph_kind differs from the policy's
        check_information_gain(self.policy, carried=len(graph.candidate_information_gain) > 0
                               or not graph.candidate_nodes)
        started = self._clock()
        chosen = decision.decide(graph, self.pose, policy=self.policy, rng=self.rng, blocked=self._blocked,
                                 completion_share=self.config.completion_share, bev=bev,
                                 transit=decision.Transit(self.config.transit_heading),
                                 avoided=self._avoided, blocked_cone=np.radians(self.config.blocked_cone),
                                 blocked_radius=self.config.blocked_radius)
        if chosen.ending:
            way = decision.retreat(self._trail, distance=self.config.retreat_distance) if chosen.cornered else []
            if way and self._retreats < MAX_RETREATS:
                return self._retreat(chosen, way)
            if graph.partial and self._partial_retries < self.config.partial_retries:
                self._partial_retries += 1
                self._asked_at = self._clock()
                return [logs.warning(f'Step {self.step}: {chosen.ending}; asking again ({self._partial_retries} of '
                                     f'{self.config.partial_retries})'), self._request()]
            return self._end(terminal=chosen.terminal, why=chosen.ending)
        self._retreats = self._partial_retries = 0
        actions = self._close_record(complete=False)
        header = self._header()
        move = self._move(chosen, header)
        self._path_at_goal = self.status.path_length
        now = self._clock()
        self._open = decision.open_record(
            chosen, graph, header=header, episode_id=self.status.episode_id, step_id=self.step, policy=self.policy.name,
            decision_time=now - self._requested_at, selection_time=now - started)
        return actions + [move, logs.info(
            f'Step {self.step}: candidate {chosen.choice.candidate} of {len(chosen.observation.candidate_nodes)}, '
            f'{chosen.choice.path_length:.2f} m along the graph')]

    def _move(self, motion: decision.Decision, header: Header) -> Move:
        """Send the robot along ``motion``'s waypoints and wait for the end of the motion."""
        self._decision, self._start = motion, pose_from_msg(self.pose).position
        self._motions_sent = self.status.motions + 1
        self._frames_at_goal = self.status.frames_used
        self.waiting = Waiting.MOTION
        return Move(*decision.motion_messages(motion, header))

    def _retreat(self, cornered: decision.Decision, way: list[Pose]) -> list[Action]:
        """Back along the trail, when every viewpoint lies behind a way found blocked; no decision is recorded."""
        actions = self._close_record(complete=False)
        self._retreats += 1
        move = self._move(cornered._replace(goal=way[-1], waypoints=way, ending='', cornered=False), self._header())
        return actions + [move, logs.warning(
            f'Step {self.step}: every viewpoint lies behind a way found blocked; backing up '
            f'{len(way)} poses along the trail (retreat {self._retreats} of {MAX_RETREATS})')]

    def _close_record(self, *, complete: bool) -> list[Action]:
        if self._open is None:
            return []
        record = decision.close_record(self._open, travel_cost=self.status.path_length - self._path_at_goal,
                                       complete=complete)
        self._open = None
        self.records.append(record)
        return [Record(record)]

    def _end(self, *, terminal: bool, why: str) -> list[Action]:
        actions = self._close_record(complete=terminal)
        self.waiting = Waiting.DONE
        return actions + [logs.info(f'Episode over after {self.step} steps: {why}'),
                          End(why, terminal, self.status.frames_used)]
