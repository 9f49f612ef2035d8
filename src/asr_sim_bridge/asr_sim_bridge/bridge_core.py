"""The simulated bridge's episode without ROS: the one copy the bridge node and the headless runner drive.

It owns the scene, camera, robot and motion, takes goals and paths as pose messages,
takes one step per ``tick`` and says what goes out: a frame's messages (colour, depth,
camera infos, points2, pose, odometry, /clock) with the episode status, or the status
alone when a motion is refused or stops. Message classes in and out, no Node.
"""

from __future__ import annotations

import time
from typing import NamedTuple

import numpy as np
from asr_msgs.msg import EpisodeStatus
from asr_msgs.srv import ResetEpisode

from asr_common import logs
from asr_common.errors import AsrError
from asr_common.geometry import Pose
from asr_common.logs import LogLine
from asr_common.ros_convert import pose_from_msg, stamp_at
from asr_sim_bridge.frame_messages import Frames, frame_messages, status_message
from asr_sim_bridge.sim.episode import Motion, MotionOutcome
from asr_sim_bridge.sim.world import BridgeConfig, load_scene, make_world


class Output(NamedTuple):
    """What to publish, by output name (clock, colour, colour_info, ..., status), and what to log."""

    messages: dict[str, object]
    duration: float  # sim seconds the step took (0 when no step was taken)
    log: list[LogLine]


class BridgeCore:
    """One simulated episode at a time; ``reset`` starts the next with a /clock that never runs backwards."""

    def __init__(self, config: BridgeConfig, *, frames: Frames, episode_id: str, clock_start: float = 0.0) -> None:
        self.frames = frames
        self.config = config
        self.scene, self.camera, self.robot = self._world(config)
        self.motion = Motion(self.robot)
        self.episode_id = episode_id
        self._clock_base = clock_start  # the first episode's start, then the sim time of earlier episodes too
        self.outcome, self.motions, self.message = MotionOutcome.NONE, 0, 'episode started'

    @staticmethod
    def _world(config: BridgeConfig) -> tuple:
        scene = load_scene(config.scene, seed=config.seed, mesh=config.mesh)
        return (scene, *make_world(config, scene))

    def stamp(self, sim_time: float | None = None):
        """The stamp of the robot's time now, or of ``sim_time`` in this episode."""
        return stamp_at(self._clock_base + (self.robot.sim_time if sim_time is None else sim_time))

    def status(self) -> EpisodeStatus:
        return status_message(self.robot, stamp=self.stamp(), map_frame=self.frames.map_frame,
                              episode_id=self.episode_id, scene=self.scene.name, seed=self.config.seed,
                              moving=self.motion.moving, outcome=self.outcome, motions=self.motions,
                              message=self.message)

    def frame(self, velocity: np.ndarray | None = None, *, duration: float = 0.0) -> Output:
        """The messages of the frame at the robot's pose (at rest unless ``velocity``), and the status after it."""
        velocity = np.zeros(3) if velocity is None else velocity
        messages = frame_messages(self.camera.render(self.robot.pose), pose=self.robot.pose, velocity=velocity,
                                  model=self.camera.model, stamp=self.stamp(), frames=self.frames)
        return Output({**messages, 'status': self.status()}, duration, [])

    def start(self, poses: list, kind: str, *, frame_id: str = '') -> Output:
        """Follow pose messages (a goal's one, a path's several) given in ``frame_id`` (empty: the map frame);
        the status alone when the motion is refused."""
        try:
            if frame_id not in ('', self.frames.map_frame):
                raise ValueError(f"it is in frame '{frame_id}', not the map frame '{self.frames.map_frame}'")
            waypoints = [pose_from_msg(pose) for pose in poses]
        except ValueError as exc:
            self.motions += 1
            return self._refuse(kind, str(exc))
        return self.follow(waypoints, kind)

    def follow(self, waypoints: list[Pose], kind: str) -> Output:
        """Follow camera poses in the map frame; the status alone when the motion is refused."""
        self.motions += 1
        try:
            rejected = self.motion.start(waypoints)
        except ValueError as exc:
            rejected = str(exc)
        if rejected:
            return self._refuse(kind, rejected)
        steps = self.motion.steps
        self.message = f'following a {kind} of {len(steps)} steps'
        return Output({}, 0.0, [logs.info(f'Following a {kind}: {len(steps)} steps, {sum(s[1] for s in steps):.2f} m')])

    def _refuse(self, kind: str, rejected: str) -> Output:
        self.motion.steps.clear()
        return self._stop(MotionOutcome.REJECTED, f'rejected {kind}: {rejected}',
                          logs.error(f'Rejected {kind}: {rejected}.'))

    @property
    def moving(self) -> bool:
        """Whether a motion has steps left (``tick`` then has a frame to give)."""
        return self.motion.moving

    def tick(self) -> Output | None:
        """The next step of the motion and its frame; the status alone when it stops; None when idle."""
        tick = self.motion.tick()
        if tick is None:
            return None
        if not tick.taken:
            return self._stop(tick.outcome, tick.message, logs.warning(f'Stopped: {tick.message}.'))
        if tick.outcome != MotionOutcome.NONE:
            self.outcome, self.message = tick.outcome, tick.message
        return self.frame(tick.velocity, duration=tick.duration)

    def _stop(self, outcome: int, message: str, line: LogLine) -> Output:
        self.outcome, self.message = outcome, message
        return Output({'status': self.status()}, 0.0, [line])

    def reset(self, request: ResetEpisode.Request) -> str:
        """Start a new episode (scene, seed, start pose); the reason it is refused ('' when done).

        A refused reset leaves the running episode as it was.
        """
        config = self.config._replace(scene=request.scene or self.config.scene, seed=request.seed)
        try:
            same = config == self.config
            scene, camera, robot = (self.scene, self.camera, self.robot) if same else self._world(config)
            start = pose_from_msg(request.start_pose) if request.use_start_pose else scene.start_pose
            problem = robot.check_goal(start) if request.use_start_pose else ''
            if problem:
                raise ValueError(f'start pose refused: {problem}')
        except (AsrError, ValueError) as exc:
            return str(exc)
        self._clock_base += self.robot.sim_time + 1.0
        self.scene, self.camera, self.robot, self.config = scene, camera, robot, config
        self.robot.reset(start)
        self.motion = Motion(self.robot)
        self.episode_id = request.episode_id or f'episode_{time.time_ns()}'
        self.outcome, self.motions, self.message = MotionOutcome.NONE, 0, 'episode started'
        return ''
