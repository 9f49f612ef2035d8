"""The robot twin's episode without ROS: the simulator seen through a driver, a base's odometry and Nav2.

It drives the bridge core (scene, camera, motion) and says what goes out, in order: the
base's odometry and TF samples, then the frames they cover. A frame goes out one step late,
once the odometry has passed its stamp (a camera's latency), so a TF reader can always
interpolate its pose; a motion's last frame goes out when the motion ends, with the base's
sample at rest. The truth is the sim's camera pose; what goes out is what a robot would know.
"""

from __future__ import annotations

from enum import Enum
from typing import NamedTuple

import numpy as np

from asr_common.camera_mount import Mount
from asr_common.geometry import Pose, rotation_angle
from asr_common.logs import LogLine
from asr_common.ros_convert import ns_of_time, time_of_ns
from asr_common.tf_buffer import Transform
from asr_sim_bridge.bridge_core import BridgeCore
from asr_sim_bridge.sim.episode import MotionOutcome
from asr_sim_bridge.twin.frames import Drift
from asr_sim_bridge.twin.messages import odometry_message, plan_message, transform_msg
from asr_sim_bridge.twin.navigator import NavError, Navigator, Route
from asr_sim_bridge.twin.odometry import OdometryClock, Sample

FRAME_OUTPUTS = ('colour', 'colour_info', 'depth', 'depth_info', 'points')


class MotionEnd(Enum):
    """How the base's motion ended, for its Nav2 goal."""

    MOVING = 'moving'
    REACHED = 'reached'
    FAILED = 'failed'


class TwinFrames(NamedTuple):
    """Frame names of what goes out (REP-105 and the Azure Kinect driver's)."""

    map_frame: str = 'map'
    odom_frame: str = 'odom'
    base_frame: str = 'base_link'


class TwinOutput(NamedTuple):
    """What to publish, in order: TF and odometry samples, then frames (by output name), then how the motion is."""

    tf: list  # TFMessage transforms (map -> odom, odom -> base_link)
    odometry: list
    frames: list[dict[str, object]]
    end: MotionEnd
    message: str
    log: list[LogLine]
    duration: float = 0.0  # sim seconds of the step taken


class TwinCore:
    """One simulated robot run; ``navigate`` starts a base goal's motion, ``tick`` takes its next step, and
    ``ended`` says how a given motion ended (None while it runs), so that a goal never takes an earlier
    motion's end for its own."""

    def __init__(self, bridge: BridgeCore, *, mount: Mount, drift: Drift, odom_rate: float,
                 frames: TwinFrames = TwinFrames()) -> None:
        self.bridge = bridge
        self.mount = mount
        self.drift = drift
        self.frames = frames
        self.clock = OdometryClock(rate=odom_rate, mount=mount)
        self.navigator = Navigator(bridge.robot, mount=mount)
        self._held: dict[str, object] | None = None
        self._last_frame: dict[str, object] | None = None
        self._previous: Sample | None = None
        self.motion = 0  # the number of the latest motion navigate started
        self._ended: tuple[int, TwinOutput] | None = None

    @property
    def robot(self):
        return self.bridge.robot

    @property
    def moving(self) -> bool:
        return self.bridge.motion.moving

    def first_frame(self) -> TwinOutput:
        """The frame at the start, the base at rest."""
        samples = self.clock.at_rest(pose=self.robot.pose, seconds=self.robot.sim_time)
        return self._output(samples, [self._frame(self.bridge.frame())], MotionEnd.REACHED, 'at the start', [])

    def navigate(self, base_goal: Pose) -> Route:
        """Plan to ``base_goal`` and start the motion (a motion under way gives way to it); the route or its error
        (no waypoints: the base is already there)."""
        route = self.navigator.route(base_goal)
        if route.error is not NavError.NONE:
            return route
        if _same_pose(route.waypoints[-1], self.robot.pose):
            return route._replace(waypoints=[], message='the base is at the goal')  # Nav2 succeeds at once
        output = self.bridge.follow(route.waypoints, 'goal')
        if 'status' in output.messages:  # the simulator refused the planned path
            return route._replace(error=NavError.NO_VALID_PATH, message=self.bridge.message)
        self.motion += 1
        return route

    def ended(self, motion: int) -> TwinOutput | None:
        """The last output of motion number ``motion`` once it is over; None while it runs."""
        if self._ended is None or self._ended[0] != motion:
            return None
        return self._ended[1]

    def plan(self, route: Route) -> object:
        return plan_message(route.base_path, stamp=self.bridge.stamp(), frame=self.frames.map_frame)

    def stop(self) -> TwinOutput:
        """Stop where the robot is (a canceled or failed goal): its last frame goes out with it at rest."""
        self.bridge.motion.steps.clear()
        return self._at_rest(MotionEnd.FAILED, 'stopped')

    def wait(self, seconds: float) -> TwinOutput:
        """Let ``seconds`` of sim time pass with the robot standing (waiting for a goal): its odometry goes on."""
        t0 = self.robot.sim_time
        self.robot.sim_time += seconds
        samples = self.clock.standing(pose=self.robot.pose, t0=t0, t1=self.robot.sim_time)
        return self._output(samples, [], MotionEnd.REACHED, 'standing', [])

    def again(self) -> TwinOutput:
        """The standing camera's last frame once more, stamped now with the base at rest: a driver streams while
        the base stands, so a subscriber that matched after a frame went out still gets one."""
        rest = self.clock.at_rest(pose=self.robot.pose, seconds=self.robot.sim_time)
        shift = 0 if self._last_frame is None else (
            ns_of_time(self.bridge.stamp(self.robot.sim_time)) - ns_of_time(self._last_frame['colour'].header.stamp))
        if shift <= 0:  # no time has passed: the same frame again would be a duplicate
            return self._output(rest, [], MotionEnd.REACHED, 'standing', [])
        headers = {id(msg.header): msg.header for msg in self._last_frame.values()}  # an image shares its info's
        for header in headers.values():
            header.stamp = time_of_ns(ns_of_time(header.stamp) + shift)
        return self._output(rest, [self._last_frame], MotionEnd.REACHED, 'standing', [])

    def tick(self) -> TwinOutput | None:
        """The next step of the motion: its samples and the frame before it; None when idle."""
        if not self.moving:
            return None
        start, t0 = self.robot.pose, self.robot.sim_time
        corners = self.bridge.motion.steps[0][3]
        output = self.bridge.tick()
        if 'colour' not in output.messages:  # blocked before the step: the robot stands where it was
            return self._at_rest(MotionEnd.FAILED, self.bridge.message, output.log)
        samples = self.clock.step(start=start, end=self.robot.pose, corners=corners, t0=t0, t1=self.robot.sim_time)
        held, self._held = self._held, self._frame(output)
        if self.moving:
            return self._output(samples, [held] if held else [], MotionEnd.MOVING, self.bridge.message,
                                output.log)._replace(duration=output.duration)
        end = MotionEnd.REACHED if self.bridge.outcome == MotionOutcome.REACHED else MotionEnd.FAILED
        rest = self.clock.at_rest(pose=self.robot.pose, seconds=self.robot.sim_time)
        frames = [frame for frame in (held, self._held) if frame]
        self._held = None
        return self._end(self._output(samples + rest, frames, end, self.bridge.message, output.log)._replace(
            duration=output.duration))

    def _at_rest(self, end: MotionEnd, message: str, log: list[LogLine] = ()) -> TwinOutput:
        rest = self.clock.at_rest(pose=self.robot.pose, seconds=self.robot.sim_time)
        frames = [self._held] if self._held else []
        self._held = None
        return self._end(self._output(rest, frames, end, message, list(log)))

    def _end(self, output: TwinOutput) -> TwinOutput:
        self._ended = (self.motion, output)
        return output

    def _frame(self, output) -> dict[str, object]:
        messages = {name: output.messages[name] for name in FRAME_OUTPUTS if name in output.messages}
        messages['ground_truth'] = output.messages['pose']
        return messages

    def _output(self, samples: list[Sample], frames: list, end: MotionEnd, message: str, log) -> TwinOutput:
        if frames:
            self._last_frame = frames[-1]
        tf, odometry = [], []
        for sample in samples:
            stamp = self.bridge.stamp(sample.seconds)
            map_odom = self.drift.map_from_odom(sample.seconds)
            odom_base = map_odom.inverse().then(Transform(sample.base.rotation, sample.base.position))
            f = self.frames
            tf += [transform_msg(map_odom, parent=f.map_frame, child=f.odom_frame, stamp=stamp),
                   transform_msg(odom_base, parent=f.odom_frame, child=f.base_frame, stamp=stamp)]
            velocity, turn_rate = self._velocity(sample)
            odometry.append(odometry_message(odom_base, velocity=velocity, turn_rate=turn_rate, stamp=stamp,
                                             odom_frame=f.odom_frame, base_frame=f.base_frame))
        return TwinOutput(tf, odometry, frames, end, message, list(log))

    def _velocity(self, sample: Sample) -> tuple[np.ndarray, float]:
        """The base's velocity in its own frame and its yaw rate since the last sample (none at rest)."""
        previous, self._previous = self._previous, sample
        if previous is None or sample.standing or sample.seconds <= previous.seconds:
            return np.zeros(3), 0.0
        dt = sample.seconds - previous.seconds
        moved = sample.base.position - previous.base.position
        turn = sample.base.rotation @ previous.base.rotation.T
        return sample.base.rotation.T @ moved / dt, float(np.arctan2(turn[1, 0], turn[0, 0])) / dt


def _same_pose(a: Pose, b: Pose, *, tolerance: float = 1e-3) -> bool:
    near = np.linalg.norm(a.position - b.position) < tolerance
    return bool(near and rotation_angle(a.rotation, b.rotation) < tolerance)

