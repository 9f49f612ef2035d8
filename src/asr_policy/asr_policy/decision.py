"""One decision of the loop at message level: graph in, path, goal and record out; when the episode ends.

Message classes only, no Node: the policy node and the headless runner decide
through these same functions, so a graph gives the same plan either way.
"""

from __future__ import annotations

from enum import Enum
from typing import NamedTuple

import numpy as np
from asr_msgs.msg import BevImage, DecisionRecord, EpisodeStatus, TopoGraph
from geometry_msgs.msg import Pose as PoseMsg
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from std_msgs.msg import Header

from asr_common.geometry import Pose, camera_pose
from asr_common.ros_convert import pose_from_msg, pose_msg
from asr_policy.avoidance import (
    Avoided,
    Segment,
    blocked_place,
    blocked_segment,
    first_step_segments,
    without_goals,
    without_headings,
    without_places,
    without_segments,
)
from asr_policy.choice import Choice, Observation, Policy
from asr_policy.observation import observation
from asr_policy.paths import Reach, path_to, reach_from
from asr_policy.rewards import reward


class Transit(Enum):
    """Where the camera looks between the robot and the goal."""

    TRAVEL = 'travel'  # along the path; the last stretch turns to the goal's view
    GOAL = 'goal'  # the goal's view the whole way
    LOOKOUT = 'lookout'  # at each node, the view of the candidate near it that sees most unexplored space


class Lookouts(NamedTuple):
    """The graph's scored candidate views, for where the camera looks on the way (``Transit.LOOKOUT``)."""

    views: list[Pose]
    exploration: np.ndarray  # (K,) share of each view's rays ending in unexplored space
    radius: float = 1.0  # metres from a path node to a candidate whose view it takes
    least: float = 0.2  # a view that sees less unexplored space than this is not worth a turn


class Decision(NamedTuple):
    """The policy's answer to one graph; ``ending`` says why the episode ends instead ('' when it goes on)."""

    observation: Observation
    choice: Choice | None
    goal: Pose | None
    waypoints: list[Pose]
    ending: str
    terminal: bool  # the ending is the paper's completion: no reachable viewpoint
    cornered: bool = False  # the ending is that every viewpoint lies behind a way found blocked


def bev_array(bev: BevImage) -> np.ndarray:
    """The BEV message's channels as (C, H, W) float32; ValueError when its data does not fill them, it is empty,
    or a value or its resolution is not finite."""
    shape = (len(bev.channels), bev.height, bev.width)
    data = np.asarray(bev.data, np.float32)
    if data.size != int(np.prod(shape)):
        raise ValueError(f'the BEV holds {data.size} values, not {shape[0]} x {shape[1]} x {shape[2]}')
    if not data.size:
        raise ValueError('the BEV is empty')
    if not np.isfinite(bev.resolution) or bev.resolution <= 0:
        raise ValueError(f'its resolution {bev.resolution} m is not a positive number')
    if not np.all(np.isfinite(data)):
        raise ValueError('it holds NaN or infinite values')
    return data.reshape(shape)


def graph_observation(graph: TopoGraph, bev: np.ndarray | None = None) -> Observation:
    """The policy's observation of a graph and, when it came, the BEV (``bev_array``) of the same step."""
    edges = np.stack([graph.edge_sources, graph.edge_targets], 1) if len(graph.edge_sources) else []
    seen = observation(positions=[(p.x, p.y, p.z) for p in graph.node_positions], features=graph.node_features,
                       edges=edges, lengths=graph.edge_lengths, candidate_nodes=graph.candidate_nodes,
                       exploration=graph.candidate_exploration, exploitation=graph.candidate_exploitation,
                       robot_node=graph.robot_node, types=graph.node_types,
                       information_gain=getattr(graph, 'candidate_information_gain', ()))  # none in older bags
    return seen._replace(bev=bev)


def _has_viewpoint(seen: Observation, reach: Reach | None, share: float) -> bool:
    """Whether a candidate reachable from the robot still sees ``share`` or more unexplored space."""
    reach = reach or reach_from(seen.robot_node, len(seen.positions), seen.edges, seen.lengths)
    reachable = np.isfinite(reach.distances[seen.candidate_nodes])
    return bool((reachable & (seen.exploration >= share)).any())


def decide(graph: TopoGraph, robot_pose: PoseMsg, *, policy: Policy, rng: np.random.Generator,
           blocked: list[Segment] | None = None, completion_share: float = 0.01,
           bev: np.ndarray | None = None, transit: Transit = Transit.TRAVEL,
           avoided: Avoided = Avoided(), blocked_cone: float = np.radians(30.0),
           blocked_radius: float = 0.25) -> Decision:
    """Choose a candidate of ``graph`` and the path to it along the graph, or say why the episode ends.

    A viewpoint is a reachable candidate that still sees unexplored space: at least
    ``completion_share`` of its scoring rays end in unknown voxels. With none left the
    reconstruction is complete (the paper's terminal state). Candidates that see only
    low-confidence Gaussians do not keep an episode going: our mapper keeps spawning
    those, so the paper's "no ROI in view" would never come.

    ``blocked``: segments the robot could not take a single step along from where it stands;
    paths avoid them, and viewpoints reachable only through them do not count as reachable.
    ``bev``: the same step's BEV (``bev_array``), which the observation carries for policies that look at it.
    ``transit``: where the camera looks on the way (the bridge turns between waypoints' headings).
    ``blocked_cone``: radians around a blocked first step's heading within which the robot's
    other ways out are closed too (``without_headings``; 0: only the blocked segments).
    ``avoided``: goals whose motion was blocked or refused, segments a motion was blocked on and
    places a step was blocked at; candidates there, paths along them and edges within
    ``blocked_radius`` of the places are not offered again while another viewpoint is left,
    or the robot walks the same blocked way over and over.
    """
    full = graph_observation(graph, bev)
    if not len(full.positions):
        return Decision(full, None, None, [], f'the graph is empty ({graph.status or "no nodes"})', False)
    seen = without_segments(full, blocked or [])
    if blocked_cone > 0:
        seen = without_headings(seen, blocked or [], cone=blocked_cone)
    fresh = without_places(without_goals(without_segments(seen, avoided.segments), avoided.goals), avoided.places,
                           radius=blocked_radius)
    reach = reach_from(fresh.robot_node, len(fresh.positions), fresh.edges, fresh.lengths)
    if _has_viewpoint(fresh, reach, completion_share):  # what it avoids only while something else is left
        seen = fresh
    else:
        reach = reach_from(seen.robot_node, len(seen.positions), seen.edges, seen.lengths)
    if not _has_viewpoint(seen, reach, completion_share):
        if len(seen.edges) < len(full.edges) and _has_viewpoint(full, None, completion_share):
            return Decision(seen, None, None, [], 'every viewpoint lies behind a path the robot found blocked', False,
                            cornered=True)
        why = ('the graph offers no reachable viewpoint: the reconstruction is complete' if not graph.partial
               else f'the graph offers no reachable viewpoint ({graph.status})')
        return Decision(seen, None, None, [], why, not graph.partial)
    choice = policy.choose(seen, rng=rng)
    goal = pose_from_msg(graph.candidate_poses[choice.candidate])
    nodes = path_to(reach, choice.node)
    lookouts = (Lookouts([pose_from_msg(p) for p in graph.candidate_poses], seen.exploration)
                if transit is Transit.LOOKOUT else None)
    waypoints = [*transit_poses(seen.positions[nodes[1:-1]], goal, transit=transit, lookouts=lookouts), goal]
    return Decision(seen, choice, goal, waypoints, '', False)


def transit_poses(points: np.ndarray, goal: Pose, *, transit: Transit, lookouts: Lookouts | None = None) -> list[Pose]:
    """The camera poses at the path's graph nodes between the robot and the goal.

    TRAVEL: each faces level toward the next point, so that the frames on the way look
    ahead into where the robot goes (often a door into unseen space); the bridge turns
    from one heading to the next along each stretch, and to the goal's view on the last.
    GOAL: each holds the goal's view, so the frames in transit look where the goal will.
    LOOKOUT: each takes the view of the candidate within ``lookouts.radius`` that sees the
    most unexplored space, if it sees ``lookouts.least`` or more; else it travels.
    """
    if transit is Transit.GOAL:
        return [Pose(goal.rotation, p) for p in points]
    following = [*points[1:], goal.position]
    poses = []
    for point, ahead in zip(points, following):
        d = np.asarray(ahead) - point
        yaw = float(np.arctan2(d[1], d[0])) if np.linalg.norm(d[:2]) > 1e-6 else None
        poses.append(camera_pose(point, yaw=yaw, pitch=0.0) if yaw is not None else Pose(goal.rotation, point))
    if transit is Transit.LOOKOUT and lookouts is not None and lookouts.views:
        poses = [_lookout(pose, lookouts) for pose in poses]
    return poses


def _lookout(pose: Pose, lookouts: Lookouts) -> Pose:
    places = np.array([v.position for v in lookouts.views])
    near = np.linalg.norm(places - pose.position, axis=1) <= lookouts.radius
    worth = near & (np.asarray(lookouts.exploration) >= lookouts.least)
    if not worth.any():
        return pose
    best = int(np.flatnonzero(worth)[np.argmax(np.asarray(lookouts.exploration)[worth])])
    return Pose(lookouts.views[best].rotation, pose.position)


def retreat(trail: list[Pose], *, distance: float) -> list[Pose]:
    """Waypoints back along the camera's own trail (newest pose last) for ``distance`` metres.

    The way out of a corner: every pose of the trail is one the robot stood at, so the
    way back is clear, where the graph's ways out were found blocked. Empty when the
    trail is too short to leave the current pose.
    """
    if not trail or distance <= 0:
        return []
    here = trail[-1].position
    way: list[Pose] = []
    travelled, last = 0.0, here
    for pose in reversed(trail[:-1]):
        step = float(np.linalg.norm(pose.position - last))
        if step < 1e-3:
            continue
        way.append(pose)
        travelled, last = travelled + step, pose.position
        if travelled >= distance:
            break
    return way


def motion_messages(decision: Decision, header: Header) -> tuple[Path, PoseStamped]:
    """The plan the bridge follows (graph nodes facing along the path, then the goal) and the goal alone."""
    plan = Path(header=header, poses=[PoseStamped(header=header, pose=pose_msg(w)) for w in decision.waypoints])
    return plan, PoseStamped(header=header, pose=pose_msg(decision.goal))


def open_record(decision: Decision, graph: TopoGraph, *, header: Header, episode_id: str, step_id: int, policy: str,
                decision_time: float, selection_time: float) -> DecisionRecord:
    """The record of a decision; its reward terms come with ``close_record`` once the next graph is known."""
    choice = decision.choice
    return DecisionRecord(
        graph_time=graph.graph_time, scoring_time=graph.scoring_time,
        header=header, episode_id=episode_id, step_id=step_id, policy=policy, chosen_candidate=choice.candidate,
        chosen_node=choice.node, goal=pose_msg(decision.goal),
        candidate_scores=np.nan_to_num(choice.scores, neginf=-1e9).astype(np.float32).tolist(),
        decision_time=decision_time, selection_time=selection_time)


def close_record(record: DecisionRecord, *, travel_cost: float, complete: bool) -> DecisionRecord:
    """Eq. (1)'s terms: the travel to the viewpoint, and the bonus when the next graph completes the scene."""
    terms = reward(travel_cost=travel_cost, complete=complete)
    record.travel_cost, record.terminal_bonus = terms.travel_cost, terms.terminal_bonus
    record.travel_cost_weight, record.reward, record.terminal = terms.travel_cost_weight, terms.reward, terms.terminal
    return record


class AfterMotion(NamedTuple):
    stalled: int  # motions in a row that took no frame
    blocked: list[Segment]  # first segments that were blocked from where the robot stands
    avoided: Avoided  # for the rest of the episode
    ending: str  # why the episode ends ('' when it goes on)


def after_motion(status: EpisodeStatus, decision: Decision, *, start: np.ndarray, frames_at_goal: int, stalled: int,
                 blocked: list[Segment], max_stalled: int, step: float, here: np.ndarray | None = None,
                 avoided: Avoided = Avoided()) -> AfterMotion:
    """What the end of a motion from ``start`` means for the episode: budget spent, stalled, or go on.

    A path blocked at its first step (of ``step`` metres, the bridge's), or one into a goal
    the bridge refused, is remembered, so that the next decision from the same place takes
    another way; once the robot moves, the memory is cleared. For the rest of the episode the
    goal of a blocked or refused motion is avoided, and so are the segment a motion was blocked
    on after it had set off from ``here`` (where it stopped) and the place its blocked step
    would have reached.
    """
    moved = status.frames_used != frames_at_goal
    goals, segments, places = list(avoided.goals), list(avoided.segments), list(avoided.places)
    failed = status.last_outcome in (EpisodeStatus.OUTCOME_BLOCKED, EpisodeStatus.OUTCOME_REJECTED)
    if failed and decision.goal is not None:
        goals.append(decision.goal.position)
    if moved and status.last_outcome == EpisodeStatus.OUTCOME_BLOCKED and decision.waypoints and here is not None:
        segments.append(blocked_segment(start, decision.waypoints, np.asarray(here, float)))
    if status.last_outcome == EpisodeStatus.OUTCOME_BLOCKED and decision.waypoints:
        stopped_at = np.asarray(start if here is None or not moved else here, float)
        places.append(blocked_place(start, decision.waypoints, stopped_at, step=step))
    avoided = Avoided(goals, segments, places)
    stalled = 0 if moved else stalled + 1
    if moved:
        blocked = []
    elif status.last_outcome == EpisodeStatus.OUTCOME_BLOCKED and decision.waypoints:
        blocked = [*blocked, *first_step_segments(start, decision.waypoints, step=step)]
    elif status.last_outcome == EpisodeStatus.OUTCOME_REJECTED and decision.waypoints:
        points = [np.asarray(start, float), *(w.position for w in decision.waypoints)]
        blocked = [*blocked, (points[-2], points[-1])]  # the way into a goal the bridge refused
    if stalled >= max_stalled:
        why = f'{stalled} goals in a row took no frame (last: {status.message})'
        return AfterMotion(stalled, blocked, avoided, why)
    if status.frames_used >= status.frame_budget or status.last_outcome == EpisodeStatus.OUTCOME_BUDGET:
        return AfterMotion(stalled, blocked, avoided, f'the frame budget of {status.frame_budget} frames is spent')
    return AfterMotion(stalled, blocked, avoided, '')
