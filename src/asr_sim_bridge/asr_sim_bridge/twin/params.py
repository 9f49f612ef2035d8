"""The robot twin's parameters: the simulator's scene settings, the driver's camera, the base and its Nav2."""

from __future__ import annotations

from typing import Any

from asr_common.camera_mount import Mount
from asr_common.errors import ConfigError
from asr_common.node_params import Param
from asr_sim_bridge.frame_messages import Frames
from asr_sim_bridge.params import PARAMS as BRIDGE_PARAMS
from asr_sim_bridge.params import bridge_config, lens_of
from asr_sim_bridge.sim.world import BridgeConfig
from asr_sim_bridge.twin.frames import Drift, tilted_mount

# An Azure Kinect's colour camera at 720P: its calibration's rational_polynomial coefficients are of this size.
KINECT_720P_DISTORTION = [0.52, -2.6, 0.0006, -0.0002, 1.5, 0.38, -2.43, 1.43]
SCENE_PARAMS = ('scene', 'seed', 'up_axis', 'free_space_resolution', 'start_position', 'bounds', 'depth_encoding',
                'depth_noise', 'motion_profile', 'max_climb', 'step', 'threads', 'colour_topic',
                'colour_info_topic', 'depth_topic', 'depth_info_topic', 'points_topic')

PARAMS = {
    **{name: BRIDGE_PARAMS[name] for name in SCENE_PARAMS},
    'real_time_factor': Param(1.0, 'sim seconds per wall second, as a real base moves (0: as fast as rendering '
                                   'allows)'),
    'publish_points': Param(False, 'publish the organised points2 cloud (the driver: point_cloud true)'),
    'depth_delay': Param(0.004, 'seconds depth is stamped after colour, as the driver stamps them apart'),
    'distortion': Param(KINECT_720P_DISTORTION, "the colour camera's rational_polynomial coefficients (camera_info d); "
                                                'the images go out distorted by them ([0.0]: none)'),
    'mount_xyz': Param([0.1, 0.0, 1.2], "base_link -> rgb_camera_link translation, metres: the camera's height is "
                                        "the twin's camera height over the floor"),
    'mount_tilt': Param(0.02, 'radians the camera looks below the horizon on its mount'),
    'drift': Param(True, 'let map -> odom drift (a slow yaw and offset), as a localisation corrects odometry'),
    'drift_yaw_rate': Param(0.002, 'rad/s of the drift'),
    'drift_velocity': Param([0.004, -0.003], 'm/s of the drift in the map'),
    'turn_step': Param(0.3, 'radians per frame while Nav2 turns the base on the spot (the mapping keeps a keyframe '
                            'per 0.3 rad); 0: a goal that only turns is refused, as the simulator refuses it'),
    'odom_rate': Param(10.0, 'Hz (sim time) of the odometry and of odom -> base_link'),
    'tf_lag': Param(0.0, 'wall seconds /tf and the odometry are held back after the frames they cover (a late TF)'),
    'map_frame': Param('map', "the twin's world frame (REP-105)"),
    'odom_frame': Param('odom', 'the odometry frame'),
    'base_frame': Param('base_link', "the base's frame"),
    'odom_topic': Param('odom', 'odometry of the base (nav_msgs/Odometry in odom_frame)'),
    'ground_truth_topic': Param('ground_truth/camera_pose', "where the camera really is at each frame (the twin's "
                                                            'world frame; for tests and evaluation only)'),
    'navigate_action': Param('navigate_to_pose', "Nav2's NavigateToPose action the twin serves"),
    'plan_topic': Param('plan', "the base's planned path, as Nav2's planner publishes it"),
    'reject_goals': Param([-1], 'goal numbers (1: the first) the twin rejects, as Nav2 rejects a goal it cannot take'),
    'abort_goals': Param([-1], 'goal numbers the twin aborts after one step, or at once when there is nothing to '
                               'drive (a controller that fails)'),
    'stall_goals': Param([-1], 'goal numbers the twin accepts and never moves for (a stuck base)'),
    'wait_for_subscribers': Param(0, 'hold the first frame until colour, its camera info, depth, the odometry and '
                                     '/tf each have this many subscribers'),
}


def twin_bridge_config(p: dict[str, Any], mount: Mount) -> BridgeConfig:
    """The simulator under the twin: a ground robot whose camera rides at the mount's height and tilt."""
    values = {**{name: p[name] for name in (*SCENE_PARAMS, 'real_time_factor', 'turn_step')}, 'mode': 'ground',
              'camera_profile': 'azure_kinect', 'width': 0, 'height': 0, 'frame_budget': 2**31 - 1,
              'camera_height': float(mount.translation[2]), 'pitch_min': p['mount_tilt'], 'pitch_max': p['mount_tilt']}
    return bridge_config(values)


def twin_mount(p: dict[str, Any]) -> Mount:
    xyz = p['mount_xyz']
    if len(xyz) != 3 or xyz[2] <= 0:
        raise ConfigError(f'mount_xyz must be [x, y, z] with the camera above the floor, not {list(xyz)}.')
    if abs(p['mount_tilt']) > 0.5:
        raise ConfigError(f"mount_tilt {p['mount_tilt']} rad is not a small tilt (at most 0.5).")
    return tilted_mount(xyz=tuple(float(v) for v in xyz), tilt=p['mount_tilt'])


def twin_drift(p: dict[str, Any]) -> Drift:
    if not p['drift']:
        return Drift()
    if len(p['drift_velocity']) != 2:
        raise ConfigError(f"drift_velocity must be [vx, vy], not {list(p['drift_velocity'])}.")
    return Drift(yaw_rate=p['drift_yaw_rate'], velocity=tuple(float(v) for v in p['drift_velocity']))


def twin_frames(p: dict[str, Any]) -> Frames:
    if p['depth_encoding'] not in ('16UC1', '32FC1'):
        raise ConfigError(f"depth_encoding '{p['depth_encoding']}' is not 16UC1 or 32FC1.")
    return Frames(map_frame=p['map_frame'], camera_frame='rgb_camera_link', depth_encoding=p['depth_encoding'],
                  points=p['publish_points'], depth_delay_ns=int(p['depth_delay'] * 1e9),
                  lens=lens_of('rational_polynomial', p['distortion']))


def goal_numbers(values: list[int]) -> frozenset[int]:
    return frozenset(v for v in values if v > 0)
