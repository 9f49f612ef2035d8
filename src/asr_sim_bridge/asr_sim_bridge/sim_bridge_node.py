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

import numpy as np
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry, Path
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image, PointCloud2

from asr_common.threads import limit_threads, resolve
from asr_msgs.msg import EpisodeStatus
from asr_msgs.srv import GetFrameBudget, ResetEpisode
from asr_sim_bridge import node_runtime
from asr_sim_bridge.bag.errors import ConfigError
from asr_sim_bridge.node_params import Param, declare
from asr_sim_bridge.frame_messages import Frames, frame_messages, status_message
from asr_sim_bridge.ros_convert import pose_from_msg, stamp_at
from asr_sim_bridge.sim.episode import Motion, MotionOutcome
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
    'threads': Param(1, 'OpenMP and BLAS threads of the renderer (0: every core)'),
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
        limit_threads(resolve(p['threads']))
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
        self.motion = Motion(self.robot)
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
        rejected = self.motion.start(waypoints)
        if rejected:
            return self._reject(kind, rejected)
        steps = self.motion.steps
        self._message = f'following a {kind} of {len(steps)} steps'
        self.get_logger().info(f'Following a {kind}: {len(steps)} steps, {sum(s[1] for s in steps):.2f} m')

    def _reject(self, kind: str, reason: str) -> None:
        self.get_logger().error(f'Rejected {kind}: {reason}.')
        self.motion.steps.clear()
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
        self.motion = Motion(self.robot)
        self._episode = request.episode_id or f'episode_{time.time_ns()}'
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
        tick = self.motion.tick()
        if tick is None:
            return
        if not tick.taken:
            self.get_logger().warning(f'Stopped: {tick.message}.')
            return self._finish(tick.outcome, tick.message)
        if self.p['real_time_factor'] > 0:
            self._next_due = time.monotonic() + tick.duration / self.p['real_time_factor']
        if tick.outcome != MotionOutcome.NONE:
            self._outcome, self._message = tick.outcome, tick.message
        self._publish_frame(tick.velocity)

    def _finish(self, outcome: int, message: str) -> None:
        self._outcome, self._message = outcome, message
        self.outputs['status'].publish(self._status())

    # --- outputs -------------------------------------------------------------------------------
    def _status(self) -> EpisodeStatus:
        return status_message(self.robot, stamp=stamp_at(self._clock_base + self.robot.sim_time),
                              map_frame=self.p['map_frame'], episode_id=self._episode, scene=self.scene.name,
                              seed=self._config.seed, moving=self.motion.moving, outcome=self._outcome,
                              motions=self._motions, message=self._message)

    def _publish_frame(self, velocity: np.ndarray) -> None:
        frame = self.camera.render(self.robot.pose)
        frames = Frames(self.p['map_frame'], self.p['camera_frame'], self.p['depth_encoding'], self.p['publish_points'])
        messages = frame_messages(frame, pose=self.robot.pose, velocity=velocity, model=self.camera.model,
                                  stamp=stamp_at(self._clock_base + self.robot.sim_time), frames=frames)
        self.clock_publisher.publish(messages.pop('clock'))
        for name, msg in messages.items():
            self.outputs[name].publish(msg)
        self.outputs['status'].publish(self._status())


def main(args: list[str] | None = None) -> int:
    return node_runtime.run_node(args, executable='sim_bridge', summary=__doc__.strip(), params=PARAMS, factory=SimBridge)


if __name__ == '__main__':
    sys.exit(main())
