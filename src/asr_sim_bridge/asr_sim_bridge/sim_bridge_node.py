"""Simulated Azure Kinect and robot: ray-cast RGB-D frames of a scene, driven by goals and paths.

Publishes with the Azure Kinect driver's names and encodings: rgb/image_raw,
depth_to_rgb/image_raw (16UC1 mm or 32FC1 m), their camera_info, an organised
points2 cloud, the camera pose in `map`, odometry, /clock and the episode status.
Takes goal_pose (PoseStamped) and plan (nav_msgs/Path); serves reset_episode and
get_frame_budget. One frame per 0.3 m step, within a 200-frame budget.
"""

from __future__ import annotations

import sys
import time
from collections import deque

import numpy as np
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry, Path
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image, PointCloud2
from std_msgs.msg import Header

from asr_msgs.msg import EpisodeStatus
from asr_msgs.srv import GetFrameBudget, ResetEpisode
from asr_sim_bridge import node_runtime
from asr_sim_bridge.bag.errors import ConfigError
from asr_sim_bridge.node_params import Param, declare
from asr_sim_bridge.ros_convert import (
    camera_info_msg,
    cloud_msg,
    image_msg,
    pose_from_msg,
    pose_msg,
    stamp_at,
)
from asr_sim_bridge.sim.kinect import depth_image, organised_cloud
from asr_sim_bridge.sim.world import BridgeConfig, load_scene, make_world

PARAMS = {
    'scene': Param('apartment', 'built-in scene (two_room, apartment, two_storey) or a .ply/.obj/.glb file'),
    'seed': Param(0, 'scene seed; seeds from 1000000 on are the held-out test family'),
    'up_axis': Param('z', 'up axis of a mesh file: x, y, z, -x, -y or -z'),
    'camera_profile': Param('sim', 'sim (512x512, 60x60 deg, 0.3-4 m) or azure_kinect (720P bgra8, 0.5-3.86 m)'),
    'width': Param(0, 'image width of the sim profile (0: 512)'),
    'height': Param(0, 'image height of the sim profile (0: 512)'),
    'depth_encoding': Param('16UC1', '16UC1 (millimetres, 0 invalid) or 32FC1 (metres, NaN invalid)'),
    'depth_noise': Param(False, 'add axial depth noise and dropouts'),
    'motion_profile': Param('sim', 'sim (1 m/s) or real (0.5 m/s, 0.2 m/s^2, limited height and pitch)'),
    'mode': Param('free_flying', 'free_flying or ground'),
    'step': Param(0.3, 'metres per step; one frame per step'),
    'frame_budget': Param(200, 'frames per episode, the first one included'),
    'real_time_factor': Param(0.0, 'sim seconds per wall second; 0: as fast as rendering allows'),
    'publish_points': Param(True, 'publish the organised points2 cloud'),
    'wait_for_subscribers': Param(0, 'hold the first frame until the colour topic has this many subscribers'),
    'qos_depth': Param(100, 'history of the reliable, transient local sensor publishers'),
    'episode_id': Param('episode_0', 'id of the first episode'),
    'map_frame': Param('map', 'world frame of poses'),
    'camera_frame': Param('rgb_camera_link', 'optical frame of images and points'),
    'colour_topic': Param('rgb/image_raw', ''), 'colour_info_topic': Param('rgb/camera_info', ''),
    'depth_topic': Param('depth_to_rgb/image_raw', ''), 'depth_info_topic': Param('depth_to_rgb/camera_info', ''),
    'points_topic': Param('points2', ''), 'pose_topic': Param('camera_pose', ''), 'odom_topic': Param('odom', ''),
    'status_topic': Param('episode_status', ''), 'goal_topic': Param('goal_pose', ''), 'path_topic': Param('plan', ''),
    'reset_service': Param('reset_episode', ''), 'budget_service': Param('get_frame_budget', ''),
}


class SimBridge(Node):
    """Owns the simulated world: renders a frame per robot step and reports the episode."""

    def __init__(self) -> None:
        super().__init__('sim_bridge')
        self.p = p = declare(self, PARAMS)
        if p['depth_encoding'] not in ('16UC1', '32FC1'):
            raise ConfigError(f"depth_encoding '{p['depth_encoding']}' is not 16UC1 or 32FC1.")
        self._config = BridgeConfig(p['scene'], p['seed'], p['up_axis'], p['camera_profile'], p['width'], p['height'],
                                    p['depth_noise'], p['motion_profile'], p['mode'], p['step'], p['frame_budget'])
        self._load(self._config)
        self._episode = p['episode_id']
        self._clock_base = 0.0  # sim time of earlier episodes: /clock never runs backwards
        sensor = node_runtime.reliable_latched(p['qos_depth'])
        self.outputs = {name: self.create_publisher(kind, p[f'{name}_topic'], sensor) for name, kind in (
            ('colour', Image), ('colour_info', CameraInfo), ('depth', Image), ('depth_info', CameraInfo),
            ('points', PointCloud2), ('pose', PoseStamped), ('odom', Odometry), ('status', EpisodeStatus))}
        self.clock_publisher = self.create_publisher(Clock, '/clock', sensor)
        self.create_subscription(PoseStamped, p['goal_topic'], self._on_goal, 10)
        self.create_subscription(Path, p['path_topic'], self._on_path, 10)
        self.create_service(ResetEpisode, p['reset_service'], self._on_reset)
        self.create_service(GetFrameBudget, p['budget_service'], self._on_budget)
        self._steps: deque = deque()
        self._plan_problem = ''
        self._outcome, self._motions, self._message = EpisodeStatus.OUTCOME_NONE, 0, 'episode started'
        self._first_frame_due = True
        self._next_due = time.monotonic()
        self._timer = self.create_timer(0.002, self._on_tick)
        self.get_logger().info(f"Scene '{self.scene.name}' (seed {p['seed']}), camera {self.camera.model.name}, "
                               f"{self.robot.mode.value} robot, {self.robot.frame_budget}-frame budget")

    def on_stop(self, _executor) -> None:
        """Frames still in flight to a slower subscriber (the recorder) are delivered before exit."""
        if not node_runtime.flush([*self.outputs.values(), self.clock_publisher], timeout_s=30.0):
            self.get_logger().warning('Not every subscriber acknowledged the last frames before shutdown')

    def _load(self, config: BridgeConfig) -> None:
        self.scene, self.camera, self.robot = self._world(config)
        self._config = config

    @staticmethod
    def _world(config: BridgeConfig) -> tuple:
        scene = load_scene(config.scene, seed=config.seed, up_axis=config.up_axis)
        return (scene, *make_world(config, scene))

    # --- inputs -------------------------------------------------------------------------------
    def _on_goal(self, msg: PoseStamped) -> None:
        self._start_motion([msg.pose], 'goal')

    def _on_path(self, msg: Path) -> None:
        self._start_motion([s.pose for s in msg.poses], 'path')

    def _start_motion(self, poses: list, kind: str) -> None:
        self._motions += 1
        try:
            waypoints = [pose_from_msg(pose) for pose in poses]
        except ValueError as exc:
            return self._reject(kind, str(exc))
        if self.robot.budget_left <= 0:
            return self._reject(kind, f'the frame budget of {self.robot.frame_budget} frames is spent')
        plan = self.robot.plan(waypoints)
        if not plan.poses:
            return self._reject(kind, plan.problem or 'the goal is where the robot already is')
        self._steps = deque(zip(plan.poses, plan.distances, plan.durations))
        self._plan_problem = plan.problem
        self._message = f'following a {kind} of {len(plan.poses)} steps'
        self.get_logger().info(f'Following a {kind}: {len(plan.poses)} steps, {sum(plan.distances):.2f} m')

    def _reject(self, kind: str, reason: str) -> None:
        self.get_logger().error(f'Rejected {kind}: {reason}.')
        self._steps.clear()
        self._finish(EpisodeStatus.OUTCOME_REJECTED, f'rejected {kind}: {reason}')

    def _on_reset(self, request: ResetEpisode.Request, response: ResetEpisode.Response) -> ResetEpisode.Response:
        """Start a new episode; a refused reset leaves the running episode as it was."""
        config = self._config._replace(scene=request.scene or self._config.scene, seed=request.seed)
        try:
            scene, camera, robot = self._world(config) if config != self._config else (self.scene, self.camera, self.robot)
            start = pose_from_msg(request.start_pose) if request.use_start_pose else scene.start_pose
            problem = robot.check_goal(start) if request.use_start_pose else ''
            if problem:
                raise ValueError(f'start pose refused: {problem}')
        except (ConfigError, ValueError) as exc:
            response.success, response.message = False, str(exc)
            self.get_logger().error(f'Reset refused: {exc}')
            return response
        self._clock_base += self.robot.sim_time + 1.0
        self.scene, self.camera, self.robot, self._config = scene, camera, robot, config
        self.robot.reset(start)
        self._episode = request.episode_id or f'episode_{time.time_ns()}'
        self._steps.clear()
        self._outcome, self._motions, self._message = EpisodeStatus.OUTCOME_NONE, 0, 'episode started'
        self._first_frame_due = True
        response.success, response.message, response.status = True, 'episode reset', self._status()
        self.get_logger().info(f"Episode '{self._episode}' on '{self.scene.name}' seed {config.seed}")
        return response

    def _on_budget(self, _request, response: GetFrameBudget.Response) -> GetFrameBudget.Response:
        response.frames_used, response.frame_budget = self.robot.frames_used, self.robot.frame_budget
        response.frames_left = max(self.robot.budget_left, 0)
        return response

    # --- stepping -----------------------------------------------------------------------------
    def _on_tick(self) -> None:
        if time.monotonic() < self._next_due:
            return
        if self._first_frame_due:
            if self.outputs['colour'].get_subscription_count() >= self.p['wait_for_subscribers']:
                self._first_frame_due = False
                self._publish_frame(np.zeros(3))
            return
        if not self._steps:
            return
        pose, distance, duration = self._steps.popleft()
        previous = self.robot.pose.position
        reason = self.robot.advance(pose, distance, duration)
        if reason:
            self._steps.clear()
            budget = self.robot.budget_left <= 0
            self.get_logger().warning(f'Stopped: {reason}.')
            return self._finish(EpisodeStatus.OUTCOME_BUDGET if budget else EpisodeStatus.OUTCOME_BLOCKED, reason)
        if self.p['real_time_factor'] > 0:
            self._next_due = time.monotonic() + duration / self.p['real_time_factor']
        if not self._steps:
            reached = not self._plan_problem
            self._outcome = EpisodeStatus.OUTCOME_REACHED if reached else EpisodeStatus.OUTCOME_BLOCKED
            self._message = 'goal reached' if reached else f'stopped: {self._plan_problem}'
        self._publish_frame((self.robot.pose.position - previous) / max(duration, 1e-9))

    def _finish(self, outcome: int, message: str) -> None:
        self._outcome, self._message = outcome, message
        self.outputs['status'].publish(self._status())

    # --- outputs ------------------------------------------------------------------------------
    def _status(self) -> EpisodeStatus:
        robot = self.robot
        done = robot.budget_left <= 0
        return EpisodeStatus(
            header=Header(stamp=stamp_at(self._clock_base + robot.sim_time), frame_id=self.p['map_frame']),
            episode_id=self._episode, scene=self.scene.name, seed=self._config.seed,
            frames_used=robot.frames_used, frame_budget=robot.frame_budget, path_length=robot.path_length,
            done=done, done_reason=EpisodeStatus.REASON_BUDGET if done else EpisodeStatus.REASON_RUNNING,
            motion=EpisodeStatus.MOTION_MOVING if self._steps else EpisodeStatus.MOTION_IDLE,
            last_outcome=self._outcome, motions=self._motions, message=self._message,
        )

    def _publish_frame(self, velocity: np.ndarray) -> None:
        frame = self.camera.render(self.robot.pose)
        stamp = stamp_at(self._clock_base + self.robot.sim_time)
        camera = Header(stamp=stamp, frame_id=self.p['camera_frame'])
        world = Header(stamp=stamp, frame_id=self.p['map_frame'])
        k = self.camera.model.intrinsics
        self.clock_publisher.publish(Clock(clock=stamp))
        if self.camera.model.colour_encoding == 'bgra8':
            colour = np.dstack([frame.rgb[..., ::-1], np.full(frame.depth.shape, 255, np.uint8)])
        else:
            colour = frame.rgb
        self.outputs['colour'].publish(image_msg(colour, self.camera.model.colour_encoding, camera))
        self.outputs['colour_info'].publish(camera_info_msg(k, camera))
        self.outputs['depth'].publish(image_msg(depth_image(frame.depth, self.p['depth_encoding']), self.p['depth_encoding'], camera))
        self.outputs['depth_info'].publish(camera_info_msg(k, camera))
        if self.p['publish_points']:
            self.outputs['points'].publish(cloud_msg(organised_cloud(frame.depth, frame.rgb, k), camera))
        pose = pose_msg(self.robot.pose)
        self.outputs['pose'].publish(PoseStamped(header=world, pose=pose))
        odom = Odometry(header=world, child_frame_id=self.p['camera_frame'])
        odom.pose.pose = pose
        odom.twist.twist.linear.x, odom.twist.twist.linear.y, odom.twist.twist.linear.z = (float(v) for v in velocity)
        self.outputs['odom'].publish(odom)
        self.outputs['status'].publish(self._status())


def main(args: list[str] | None = None) -> int:
    return node_runtime.run_node(args, executable='sim_bridge', summary=__doc__.strip(), params=PARAMS, factory=SimBridge)


if __name__ == '__main__':
    sys.exit(main())
