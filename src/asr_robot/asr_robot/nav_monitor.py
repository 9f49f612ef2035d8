"""A real robot's episode status: the motions Nav2 makes toward the policy's goals, and the frames the map took.

The policy node waits on an EpisodeStatus as the simulated bridge publishes it. On a robot the
goal goes to Nav2, and this core turns what Nav2 and the robot report into the same status: a
motion starts when a goal is sent, and is over when that goal succeeded (reached), was rejected,
aborted or canceled, or when the odometry shows the robot stuck for a timeout. Only the motion's
own goal ends it: sent through the ``navigate_to_pose`` action, the goal is known by its id;
sent on ``goal_pose`` (the fallback), the motion takes the first goal that Nav2's action status
lists and did not list when the goal was sent. Nav2 aborts a goal that a newer one preempts, and
that word ends nothing. The frame budget counts the keyframes the mapping node integrated.
Nav2's word comes before the mapping has integrated the keyframe taken where the base
stopped, so an ended goal waits (settles) until the odometry shows the base standing after it
moved for the goal (two messages in a row without twist or a change of pose) and the mapping
node has taken in (integrated, or skipped as no keyframe) a frame stamped at or after the last
odometry that showed it moving, or for a settle timeout: the policy's next decision then sees the view
from the goal, and a goal that took a frame is not counted as stalled. The rest is the
odometry's, not the newest odometry's stamp at Nav2's word: under load the odometry can reach
this node after Nav2's result, and a frame from before the stop must not end the wait.
A goal Nav2 cannot follow (a position not finite or 1000 km away, no valid orientation) ends its
motion at once as rejected, as the simulated bridge answers it; odometry at such a position and
a map update of another episode or of fewer keyframes than counted are not taken.
No rclpy: plain values in, a status message out.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from asr_msgs.msg import EpisodeStatus
from std_msgs.msg import Header

from asr_common.geometry import position_problem

# action_msgs/msg/GoalStatus: STATUS_UNKNOWN (0) to STATUS_ABORTED (6)
GOAL_SUCCEEDED, GOAL_CANCELED, GOAL_ABORTED = 4, 5, 6
GOAL_CODES = range(7)
_ENDED = {GOAL_SUCCEEDED: (EpisodeStatus.OUTCOME_REACHED, 'reached'),
          GOAL_ABORTED: (EpisodeStatus.OUTCOME_BLOCKED, 'aborted by Nav2'),
          GOAL_CANCELED: (EpisodeStatus.OUTCOME_BLOCKED, 'canceled')}
# NavigateToPose's error_code of a failed planner (ComputePathToPose's 200-299 in Jazzy's nav2_msgs: goal outside
# the map or occupied, no valid path): Nav2 refused the goal itself, as the simulator refuses one it cannot reach,
# so the policy avoids that goal rather than the way it set off on
PLANNER_ERRORS = range(200, 300)


def goal_problem(position, orientation_xyzw) -> str | None:
    """Why Nav2 cannot follow a goal pose, or None."""
    q = np.asarray(orientation_xyzw, dtype=float)
    problem = position_problem(position)
    if problem is None and not (np.all(np.isfinite(q)) and np.any(np.abs(q) > 1e-9)):
        problem = 'its orientation is not a valid quaternion'
    return problem


def unknown_codes(goals: list[tuple[bytes, int]]) -> list[int]:
    """The status codes of Nav2's (goal id, status) list that action_msgs does not define."""
    return sorted({code for _, code in goals if code not in GOAL_CODES})


class MonitorConfig(NamedTuple):
    """The episode a robot runs and when a motion counts as stuck."""

    episode_id: str = 'robot'
    scene: str = 'real'
    frame_budget: int = 200
    stuck_timeout_s: float = 20.0
    stuck_distance: float = 0.1
    settle_timeout_s: float = 2.0
    rest_speed: float = 0.02  # m/s and rad/s of the odometry's twist below which, its pose changed by no more
    rest_turn_rate: float = 0.05  # than 5 mm and 0.005 rad since the message before, the base stands


class Settling(NamedTuple):
    """A goal Nav2 ended, waiting for the keyframe taken where the base stopped."""

    outcome: int
    why: str
    since_s: float


class NavMonitor:
    """The status fields and what moves them; each ``on_*`` returns a line to log when the status changed."""

    def __init__(self, config: MonitorConfig) -> None:
        self.config = config
        self.frames_used = 0
        self.path_length = 0.0
        self.motion = EpisodeStatus.MOTION_IDLE
        self.last_outcome = EpisodeStatus.OUTCOME_NONE
        self.motions = 0
        self.done = False
        self.message = 'waiting for a goal'
        self._position: np.ndarray | None = None
        self._progress: tuple[np.ndarray | None, float] | None = None  # where and when the robot last made progress
        self._goal: bytes | None = None  # the current motion's Nav2 goal, None until known
        self._listed: frozenset[bytes] = frozenset()  # the goals in Nav2's last action status
        self._listed_at_goal: frozenset[bytes] = frozenset()  # those listed when the motion's goal was sent
        self._odom_stamp_ns = 0
        self._settling: Settling | None = None
        self._moved = False  # since the motion's goal was sent
        self._last_odom: tuple[np.ndarray, float] | None = None  # position and yaw
        self._moving_ns = 0  # the stamp of the last odometry that showed the base moving
        self._standing = 0  # odometry messages in a row that showed it standing
        self._frames_stamp_ns = 0  # the newest map update's

    def on_goal(self, *, now_s: float, problem: str | None = None, goal_id: bytes | None = None) -> str:
        """The policy's goal went to Nav2 (as ``goal_id`` through the action, None on goal_pose): a motion
        starts, or, with the ``problem`` Nav2 cannot follow it for, it is over at once (rejected)."""
        self.motions += 1
        self._settling = None
        self._moved = False
        self._goal, self._listed_at_goal = goal_id, self._listed
        if problem is not None:
            return self._end_motion(EpisodeStatus.OUTCOME_REJECTED, f'goal {self.motions} refused: {problem}')
        self.motion = EpisodeStatus.MOTION_MOVING
        self._progress = (self._position, now_s)
        self.message = f'goal {self.motions} sent to Nav2'
        return self.message

    def on_goal_response(self, goal_id: bytes, *, accepted: bool) -> str | None:
        """Nav2's answer to a goal sent through the action: a rejected one ends its motion."""
        if accepted or goal_id != self._goal or self.motion != EpisodeStatus.MOTION_MOVING:
            return None
        return self._end_motion(EpisodeStatus.OUTCOME_REJECTED, f'goal {self.motions} rejected by Nav2')

    def on_goal_result(self, goal_id: bytes, code: int, *, now_s: float, error_code: int = 0,
                       error_msg: str = '') -> str | None:
        """The end of a goal sent through the action (its GoalStatus code and NavigateToPose's error): the
        motion's own goal ends it; a superseded goal's end is not the motion's."""
        if goal_id != self._goal or code not in _ENDED:
            return None
        detail = f' (error {error_code}: {error_msg[:200]})' if error_code or error_msg else ''
        refused = code == GOAL_ABORTED and error_code in PLANNER_ERRORS
        return self._goal_ended(code, detail, now_s=now_s, refused=refused)

    def on_feedback(self, goal_id: bytes, *, distance_remaining: float, recoveries: int) -> None:
        """NavigateToPose's feedback on the motion's goal, into the status message."""
        if goal_id == self._goal and self.motion == EpisodeStatus.MOTION_MOVING and self._settling is None:
            self.message = (f'goal {self.motions}: {distance_remaining:.2f} m to go'
                            + (f', {recoveries} recoveries' if recoveries else ''))

    def on_nav_status(self, goals: list[tuple[bytes, int]], *, now_s: float) -> str | None:
        """Nav2's (goal id, status) list: the end of the motion's goal ends the motion. A goal sent on goal_pose
        is the first goal listed that was not listed when it was sent."""
        self._listed = frozenset(goal for goal, _ in goals)
        if self.motion != EpisodeStatus.MOTION_MOVING:
            return None
        if self._goal is None:
            new = [goal for goal, _ in goals if goal not in self._listed_at_goal]
            self._goal = new[0] if new else None
        code = next((code for goal, code in goals if goal == self._goal), None)
        return None if code not in _ENDED else self._goal_ended(code, '', now_s=now_s)

    def _goal_ended(self, code: int, detail: str, *, now_s: float, refused: bool = False) -> str | None:
        outcome, how = (EpisodeStatus.OUTCOME_REJECTED, "refused by Nav2's planner") if refused else _ENDED[code]
        if self.motion != EpisodeStatus.MOTION_MOVING:
            return None
        if self.config.settle_timeout_s <= 0:
            return self._end_motion(outcome, f'the goal was {how}{detail}')
        if self._settling is None:
            self._settling = Settling(outcome, f'the goal was {how}{detail}', now_s)
        return self._settled()

    def on_odom(self, position: np.ndarray, *, now_s: float, stamp_ns: int = 0, yaw: float = 0.0, speed: float = 0.0,
                turn_rate: float = 0.0) -> str | None:
        """The base's odometry (its twist's ``speed`` and ``turn_rate``): path length, whether it stands, progress
        of the motion, and the stuck test."""
        position = np.asarray(position, dtype=float)
        if position_problem(position) is not None:
            return None
        self._odom_stamp_ns = max(self._odom_stamp_ns, stamp_ns)
        self._note_rest(position, yaw, stamp_ns=stamp_ns, moving=speed > self.config.rest_speed
                        or abs(turn_rate) > self.config.rest_turn_rate)
        if self._position is not None:
            self.path_length += float(np.linalg.norm(position - self._position))
        self._position = position
        if self.motion == EpisodeStatus.MOTION_MOVING:
            start = self._progress[0] if self._progress is not None else None
            if start is None or np.linalg.norm(position - start) >= self.config.stuck_distance:
                self._progress = (position, now_s)
        return self._settled() or self.tick(now_s=now_s)

    def _note_rest(self, position: np.ndarray, yaw: float, *, stamp_ns: int, moving: bool) -> None:
        """Whether the base stands: by its twist, and where a driver leaves the twist empty, by its pose."""
        if self._last_odom is not None:
            turned = abs((yaw - self._last_odom[1] + np.pi) % (2 * np.pi) - np.pi)
            moving = moving or float(np.linalg.norm(position - self._last_odom[0])) > 0.005 or turned > 0.005
        self._last_odom = (position, yaw)
        if moving:
            self._moved, self._moving_ns, self._standing = True, stamp_ns, 0
        else:
            self._standing += 1

    def _settled(self) -> str | None:
        """The settling goal is over once the map took in a frame from where the base came to stand."""
        if self._settling is None or not self._moved or self._standing < 2 or self._frames_stamp_ns < self._moving_ns:
            return None
        return self._end_motion(self._settling.outcome, self._settling.why)

    def tick(self, *, now_s: float) -> str | None:
        """A settling goal without its keyframe for the settle timeout, or a motion without progress for the
        stuck timeout, is over."""
        if self._settling is not None:
            if now_s - self._settling.since_s < self.config.settle_timeout_s:
                return None
            return self._end_motion(self._settling.outcome, self._settling.why)
        if self.motion != EpisodeStatus.MOTION_MOVING or self._progress is None:
            return None
        if now_s - self._progress[1] < self.config.stuck_timeout_s:
            return None
        return self._end_motion(EpisodeStatus.OUTCOME_BLOCKED,
                                f'stuck: moved less than {self.config.stuck_distance} m in '
                                f'{self.config.stuck_timeout_s:g} s')

    def frames_problem(self, frames_integrated: int, episode_id: str) -> str | None:
        """Why a map update is not taken (another episode's, fewer keyframes than counted), or None."""
        if episode_id not in ('', self.config.episode_id):
            return f'it is of episode {episode_id[:80]!r}, not {self.config.episode_id!r}'
        if frames_integrated < self.frames_used:
            return f'it counts {frames_integrated} keyframes, fewer than the {self.frames_used} counted before'
        return None

    def on_frames(self, frames_integrated: int, *, stamp_ns: int = 0, seen_ns: int = 0) -> str | None:
        """The mapping node's keyframe count, of frames up to ``stamp_ns`` (and taken in, integrated or skipped as
        no keyframe, up to ``seen_ns``): the budget ends the episode when it is spent, and a settling goal is over
        once the frames taken in reach the moment the base came to stand."""
        counted = frames_integrated != self.frames_used
        self.frames_used = frames_integrated
        self._frames_stamp_ns = max(self._frames_stamp_ns, stamp_ns, seen_ns)
        if counted and self.frames_used >= self.config.frame_budget and not self.done:
            self.done = True
            return self._end_motion(EpisodeStatus.OUTCOME_BUDGET,
                                    f'the frame budget of {self.config.frame_budget} frames is spent')
        line = f'{self.frames_used} keyframes of {self.config.frame_budget}' if counted else None
        ended = self._settled()
        if ended is not None:
            return ended if line is None else f'{line}; {ended}'
        return line

    def _end_motion(self, outcome: int, why: str) -> str:
        self._settling = None
        self.motion = EpisodeStatus.MOTION_IDLE
        self.last_outcome = outcome
        self._progress = None
        self.message = why
        return f'Motion {self.motions} over: {why}'

    @property
    def odom_stamp_ns(self) -> int:
        """The newest odometry's stamp: the robot's sensor clock (0 before any odometry)."""
        return self._odom_stamp_ns

    def status(self, header: Header) -> EpisodeStatus:
        """The status message, as the simulated bridge fills it."""
        return EpisodeStatus(
            header=header, episode_id=self.config.episode_id, scene=self.config.scene, frames_used=self.frames_used,
            frame_budget=self.config.frame_budget, path_length=self.path_length, done=self.done,
            done_reason=EpisodeStatus.REASON_BUDGET if self.done else EpisodeStatus.REASON_RUNNING,
            motion=self.motion, last_outcome=self.last_outcome, motions=self.motions, message=self.message)
