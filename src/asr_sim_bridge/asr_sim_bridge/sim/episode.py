"""An episode of the simulated robot: pose, frame budget, path length and sim time, honestly accumulated."""

from __future__ import annotations

from collections import deque
from enum import IntEnum
from typing import NamedTuple

import numpy as np

from asr_common.geometry import Pose, camera_pose, rotation_angle, yaw_pitch
from asr_common.ground_reach import GroundReach
from asr_sim_bridge.sim.robot import (
    CollisionChecker,
    Mode,
    MotionProfile,
    Outcome,
    Step,
    slerp_yaw_pitch,
    step_durations,
    step_marks,
)

STEP = 0.3
FRAME_BUDGET = 200


def _chain_length(points: list[np.ndarray]) -> float:
    return float(sum(np.linalg.norm(b - a) for a, b in zip(points[:-1], points[1:])))


class Plan(NamedTuple):
    """Planned steps towards a goal; ``problem`` says why the plan stops short ('' if it does not)."""

    poses: list[Pose]
    distances: list[float]  # along the path, corners included
    durations: list[float]
    problem: str
    corners: list[list[np.ndarray]] = []  # waypoints passed between the previous step and this one


class SimRobot:
    """Moves the camera through a scene in fixed steps, one frame per step, within a frame budget."""

    def __init__(
        self, checker: CollisionChecker, *, profile: MotionProfile, mode: Mode, step: float = STEP,
        frame_budget: int = FRAME_BUDGET, reach: GroundReach = GroundReach(), turn_step: float = 0.0,
    ) -> None:
        self.checker = checker
        self.profile = profile
        self.mode = mode
        self.step = step
        self.frame_budget = frame_budget
        self.reach = reach  # ground mode: camera height, pitch range, step height
        self.turn_step = turn_step  # radians per frame turning on the spot; 0: no frame on the spot (the paper)
        self.reset(checker.scene.start_pose)

    def reset(self, pose: Pose) -> None:
        """Start a new episode at ``pose``; its first frame counts against the budget."""
        self.pose = pose
        self.pose = self._constrained(pose.position, *slerp_yaw_pitch(pose, pose, 0.0)) or pose
        self.frames_used = 1
        self.path_length = 0.0
        self.sim_time = 0.0

    @property
    def budget_left(self) -> int:
        return self.frame_budget - self.frames_used

    def check_goal(self, pose: Pose) -> str:
        """Why a goal cannot be accepted, or '' when it can."""
        if not (np.all(np.isfinite(pose.position)) and np.all(np.isfinite(pose.rotation))):
            return 'the goal has NaN or infinite values'
        low, high = self.checker.scene.bounds
        if np.any(pose.position < low) or np.any(pose.position > high):
            return f'the goal {np.round(pose.position, 2).tolist()} lies outside the scene bounds'
        where = np.round(pose.position, 2).tolist()
        target = pose.position
        if self.mode is Mode.GROUND:
            target = self._on_floor(pose.position, from_height=pose.position[2], stepping=False)
            if target is None:
                return (f'the goal {where} is not {self.reach.camera_height} m above a floor (within '
                        f'{self.reach.max_climb} m), where a ground robot carries its camera')
        if not self.checker.free(target)[0]:
            return f'the goal {where} lies inside an obstacle or outside free space'
        return ''

    def plan(self, waypoints: list[Pose]) -> Plan:
        """The steps that would follow ``waypoints`` (the last is the goal); rejected goals have no steps."""
        if not waypoints:
            return Plan([], [], [], 'the path is empty')
        rejected = self.check_goal(waypoints[-1])
        if rejected:
            return Plan([], [], [], rejected)
        marks = step_marks(self.pose.position, [w.position for w in waypoints], step=self.step)
        if not marks and self.turn_step > 0:
            return self._turn(waypoints[-1])
        # Each pose of a path carries its orientation: a step turns from the orientation of
        # its segment's first waypoint (the robot's own at the start) toward the next one's.
        headings = [self.pose, *waypoints]
        poses: list[Pose] = []
        corners: list[list[np.ndarray]] = []
        problem = ''
        segment = 0
        for mark in marks:
            height = poses[-1].position[2] if poses else None
            turn = slerp_yaw_pitch(headings[mark.segment], headings[mark.segment + 1], mark.fraction)
            pose = self._constrained(mark.position, *turn, from_height=height)
            if pose is None:
                problem = (f'there is no floor under {np.round(mark.position, 2).tolist()} within a step '
                           f'({self.reach.max_climb} m) of the last for a ground robot')
                break
            # The robot follows the path itself, not the chord between two steps: a step that
            # passes a waypoint goes through it (at the step's height for a ground robot).
            passed = [w.position.copy() for w in waypoints[segment:mark.segment]]
            if self.mode is Mode.GROUND:
                for corner in passed:
                    corner[2] = pose.position[2]
            corners.append(passed)
            poses.append(pose)
            segment = mark.segment
        if poses and not problem and self.mode is Mode.GROUND:
            problem = self._off_the_goals_floor(poses[-1], waypoints[-1])
        distances = [_chain_length([a.position, *via, b.position])
                     for a, b, via in zip([self.pose, *poses[:-1]], poses, corners)]
        # a step that turns far in a short way (the last one, onto the goal's heading) takes the turn's time
        turns = [rotation_angle(a.rotation, b.rotation) for a, b in zip([self.pose, *poses[:-1]], poses)]
        durations = [max(time, turn / self.profile.turn_rate)
                     for time, turn in zip(step_durations(distances, self.profile) if distances else [], turns)]
        return Plan(poses, distances, durations, problem, corners)

    def _off_the_goals_floor(self, last: Pose, goal: Pose) -> str:
        """Why a ground path's last step is not the goal's place (it stayed on another floor), or ''."""
        target = self._on_floor(goal.position, from_height=goal.position[2], stepping=False)
        if target is None or abs(last.position[2] - target[2]) < 1e-6:
            return ''
        return (f'the path reaches {np.round(last.position, 2).tolist()}, on another floor than the goal '
                f'{np.round(target, 2).tolist()}')

    def _turn(self, goal: Pose) -> Plan:
        """A turn on the spot to the goal's heading and pitch, one frame every ``turn_step`` radians."""
        (y0, p0), (y1, p1) = yaw_pitch(self.pose), yaw_pitch(goal)
        angle = max(abs((y1 - y0 + np.pi) % (2 * np.pi) - np.pi), abs(p1 - p0))
        count = int(np.ceil(angle / self.turn_step - 1e-9))
        poses = [self._constrained(self.pose.position, *slerp_yaw_pitch(self.pose, goal, (k + 1) / count))
                 for k in range(count)]
        duration = angle / count / self.profile.turn_rate if count else 0.0
        return Plan(poses, [0.0] * count, [duration] * count, '', [[] for _ in range(count)])

    def advance(self, pose: Pose, distance: float, duration: float, *, corners: list[np.ndarray] = ()) -> str:
        """Take one planned step (through ``corners``), or say why not ('' when taken): budget spent or path blocked."""
        if self.budget_left <= 0:
            return f'the frame budget of {self.frame_budget} frames is spent'
        chain = [self.pose.position, *corners, pose.position]
        if not all(self.checker.move_is_free(a, b) for a, b in zip(chain[:-1], chain[1:])):
            return f'the path is blocked before {np.round(pose.position, 2).tolist()}'
        self.pose = pose
        self.frames_used += 1
        self.path_length += distance
        self.sim_time += duration
        return ''

    def follow(self, waypoints: list[Pose]) -> Outcome:
        """Move along ``waypoints`` until the goal is reached, the path is blocked or the budget is spent."""
        plan = self.plan(waypoints)
        if not plan.poses and plan.problem:
            return Outcome([], False, plan.problem)
        steps: list[Step] = []
        for pose, distance, duration, corners in zip(plan.poses, plan.distances, plan.durations, plan.corners):
            reason = self.advance(pose, distance, duration, corners=corners)
            if reason:
                return Outcome(steps, False, f'{reason}; stopped after {len(steps)} steps')
            steps.append(Step(pose, distance, duration))
        return Outcome(steps, not plan.problem, plan.problem)

    def _on_floor(self, position: np.ndarray, *, from_height: float | None = None,
                  stepping: bool = True) -> np.ndarray | None:
        """The camera position above the floor under ``position`` that a camera at ``from_height`` steps onto.

        The floor must lie within ``max_climb`` of the one under the camera: None where there is
        none, or a rise or drop no step takes (a table's top is not a floor to step onto). A
        ``stepping`` base also needs its column clear from a step's height up to the camera: a
        probe that starts inside a solid (a slab's edge, a low box) meets its underside, which is
        no floor.
        """
        reach = self.reach
        reference = (self.pose.position[2] if from_height is None else from_height) - reach.camera_height
        probe = np.array([position[0], position[1], reference + reach.max_climb])
        floor = self.checker.floor_below(probe, reach=2 * reach.max_climb)
        if floor is None:
            return None
        above = np.array([position[0], position[1], reference + reach.camera_height])
        if stepping and self.checker.floor_below(above, reach=reach.camera_height - reach.max_climb) is not None:
            return None
        return np.array([position[0], position[1], floor + reach.camera_height])

    def _constrained(self, position: np.ndarray, yaw: float, pitch: float, *,
                     from_height: float | None = None) -> Pose | None:
        position = np.asarray(position, float)
        if self.mode is Mode.GROUND:
            position = self._on_floor(position, from_height=from_height)
            if position is None:
                return None
        if self.profile.height_range is not None and self.mode is Mode.FREE_FLYING:
            position = np.array([*position[:2], np.clip(position[2], *self.profile.height_range)])
        if self.profile.pitch_limit is not None:
            pitch = float(np.clip(pitch, -self.profile.pitch_limit, self.profile.pitch_limit))
        if self.mode is Mode.GROUND:
            pitch = self.reach.clamp_pitch(pitch)
        return camera_pose(position, yaw=yaw, pitch=pitch)


class MotionOutcome(IntEnum):
    """How the latest motion ended (the values of asr_msgs/EpisodeStatus OUTCOME_*)."""

    NONE = 0
    REACHED = 1
    BLOCKED = 2
    REJECTED = 3
    BUDGET = 4


class Tick(NamedTuple):
    """One step of a motion: taken or not, the outcome once the motion is over (NONE while it goes on)."""

    taken: bool
    outcome: MotionOutcome
    message: str
    velocity: np.ndarray
    duration: float


class Motion:
    """The robot's current motion, one step per ``tick``: what the bridge node and the headless runner share."""

    def __init__(self, robot: SimRobot) -> None:
        self.robot = robot
        self.steps: deque[tuple[Pose, float, float, list[np.ndarray]]] = deque()
        self.problem = ''

    @property
    def moving(self) -> bool:
        return bool(self.steps)

    def start(self, waypoints: list[Pose]) -> str:
        """Plan the motion along ``waypoints``; the reason it is rejected, or '' when accepted."""
        self.steps.clear()
        if self.robot.budget_left <= 0:
            return f'the frame budget of {self.robot.frame_budget} frames is spent'
        plan = self.robot.plan(waypoints)
        if not plan.poses:
            return plan.problem or 'the goal is where the robot already is'
        self.steps = deque(zip(plan.poses, plan.distances, plan.durations, plan.corners))
        self.problem = plan.problem
        return ''

    def tick(self) -> Tick | None:
        """Take the next step (None when idle)."""
        if not self.steps:
            return None
        pose, distance, duration, corners = self.steps.popleft()
        previous = self.robot.pose.position
        reason = self.robot.advance(pose, distance, duration, corners=corners)
        if reason:
            self.steps.clear()
            outcome = MotionOutcome.BUDGET if self.robot.budget_left <= 0 else MotionOutcome.BLOCKED
            return Tick(False, outcome, reason, np.zeros(3), duration)
        velocity = (self.robot.pose.position - previous) / max(duration, 1e-9)
        if self.steps:
            return Tick(True, MotionOutcome.NONE, '', velocity, duration)
        if self.problem:
            return Tick(True, MotionOutcome.BLOCKED, f'stopped: {self.problem}', velocity, duration)
        return Tick(True, MotionOutcome.REACHED, 'goal reached', velocity, duration)
