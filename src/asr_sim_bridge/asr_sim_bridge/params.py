"""The simulated bridge's parameters and the typed configuration of its core (no rclpy)."""

from __future__ import annotations

from typing import Any

from asr_common import ground_reach, names
from asr_common.camera_mount import FORWARD_OPTICAL_XYZW, mount_from
from asr_common.errors import ConfigError
from asr_common.lens import MODELS, Lens, LensError, lens_from
from asr_common.node_params import Param
from asr_sim_bridge.frame_messages import Frames
from asr_sim_bridge.sim.mesh_files import mesh_options
from asr_sim_bridge.sim.world import BridgeConfig

DEPTH_ENCODINGS = ('16UC1', '32FC1')

PARAMS = {
    'scene': Param('apartment', 'built-in scene (two_room, apartment, two_storey) or a .ply/.obj/.glb file'),
    'seed': Param(0, 'scene seed: training scenes below 1000000, validation scenes below 2000000, then the test '
                     'scenes Table I reports'),
    'up_axis': Param('z', 'up axis of a mesh file: x, y, z, -x, -y or -z', dynamic_typing=True),
    'free_space_resolution': Param(0.1, "metres per free-space voxel of a mesh file (coarsened, with a log line, "
                                        'where the grid would pass 33.5 million voxels)'),
    'start_position': Param([], 'x y z of the start in a mesh file, after the up-axis turn ([]: a clear spot '
                                'camera_height above the ground near the centre)'),
    'bounds': Param([], 'x0 y0 z0 x1 y1 z1: explore only this box of a mesh file ([]: its extent plus 1 m)'),
    'camera_profile': Param('sim', 'sim (512x512, 60x60 deg, 0.3-4 m) or azure_kinect (720P bgra8, 0.5-3.86 m)'),
    'width': Param(0, 'image width of the sim profile (0: 512)'),
    'height': Param(0, 'image height of the sim profile (0: 512)'),
    'depth_encoding': Param('16UC1', '16UC1 (millimetres, 0 invalid) or 32FC1 (metres, NaN invalid)'),
    'depth_noise': Param(False, 'add axial depth noise and dropouts'),
    'motion_profile': Param('sim', 'sim (1 m/s) or real (0.5 m/s, 0.2 m/s^2, limited height and pitch)'),
    'mode': Param('free_flying', 'free_flying or ground (the camera poses of camera_height, pitch_min/max and '
                                 'max_climb, which the skeleton reads too; asr_bringup config/modes/ground.yaml)'),
    **ground_reach.PARAMS,
    'step': Param(0.3, 'metres per step; one frame per step'),
    'turn_step': Param(0.0, 'radians per frame when a goal asks only for a turn on the spot '
                            '(0: the paper, no frame and the goal is refused)'),
    'frame_budget': Param(200, 'frames per episode, the first one included'),
    'real_time_factor': Param(0.0, 'sim seconds per wall second; 0: as fast as rendering allows'),
    'publish_points': Param(True, 'publish the organised points2 cloud'),
    'wait_for_subscribers': Param(0, 'hold the first frame until colour, its camera info and depth each have this '
                                     'many subscribers'),
    'wait_for_odom_subscribers': Param(0, 'and until the odometry has this many (odom_child base_link: the odometry '
                                          "is the frames' pose source, and its subscribers are volatile, as for a "
                                          'real base)'),
    'qos_depth': Param(100, 'history of the reliable, transient local sensor publishers'),
    'threads': Param(1, 'OpenMP and BLAS threads of the renderer (0: every core)'),
    'episode_id': Param('episode_0', 'id of the first episode'),
    'map_frame': Param(names.MAP_FRAME, 'world frame of poses'),
    'camera_frame': Param('rgb_camera_link', 'optical frame of images and points'),
    'colour_topic': Param(names.COLOUR, 'colour image out'),
    'colour_info_topic': Param(names.COLOUR_INFO, 'camera info of the colour image'),
    'depth_topic': Param(names.DEPTH, 'depth registered to colour'),
    'depth_info_topic': Param(names.DEPTH_INFO, 'camera info of the depth image'),
    'points_topic': Param('points2', 'organised point cloud (Azure Kinect layout)'),
    'pose_topic': Param(names.CAMERA_POSE, 'camera (optical frame) pose in the map frame'),
    'odom_topic': Param('odom', 'odometry of the camera (or of the base, odom_child base_link)'),
    'odom_child': Param('camera', "odometry of the camera (its optical frame's pose) or of base_link (a base that "
                        'carries the camera on mount_xyz and mount_quaternion, as a real robot reports it)'),
    'mount_xyz': Param([0.0, 0.0, 1.2], 'base_link -> camera optical frame translation, metres (odom_child base_link)'),
    'mount_quaternion': Param(list(FORWARD_OPTICAL_XYZW), 'base_link -> camera optical frame rotation [x, y, z, w]'),
    'depth_delay': Param(0.0, 'seconds depth (and its camera_info) is stamped after colour, as the Azure Kinect '
                         'driver stamps them apart; 0: the same stamp'),
    'distortion_model': Param('plumb_bob', "camera_info's model: plumb_bob or rational_polynomial (the Azure Kinect "
                              "driver's)"),
    'distortion': Param([0.0], "the model's coefficients, camera_info's d (5 for plumb_bob, 8 for rational_polynomial; "
                               '[0.0]: none); the images go out distorted by them'),
    'lens_field_only': Param(False, "with a distortion: send the pinhole images undistorted, their depth 0 where the "
                                    "lens sees nothing (its field without its resampling: what rectification costs "
                                    "apart from the lens's narrower view)"),
    'status_topic': Param(names.EPISODE_STATUS, 'episode status out'),
    'goal_topic': Param(names.GOAL_POSE, 'a goal to move to (PoseStamped)'),
    'path_topic': Param(names.PLAN, 'a path to follow (nav_msgs/Path)'),
    'reset_service': Param('reset_episode', 'reset_episode service'),
    'budget_service': Param('get_frame_budget', 'get_frame_budget service'),
}


def bridge_config(p: dict[str, Any]) -> BridgeConfig:
    """What the bridge simulates, from its parameter values."""
    reach = ground_reach.ground_reach(p)
    up_axis = 'y' if p['up_axis'] is True else p['up_axis']  # ROS reads a bare -p up_axis:=y as YAML 1.1's true
    mesh = mesh_options(up_axis=up_axis, free_space_resolution=p['free_space_resolution'],
                        start_position=p['start_position'], bounds=p['bounds'], start_height=reach.camera_height)
    return BridgeConfig(scene=p['scene'], seed=p['seed'], camera_profile=p['camera_profile'],
                        width=p['width'], height=p['height'], depth_noise=p['depth_noise'],
                        motion_profile=p['motion_profile'], mode=p['mode'], step=p['step'],
                        frame_budget=p['frame_budget'], turn_step=p['turn_step'],
                        reach=reach, mesh=mesh)


def frames_config(p: dict[str, Any]) -> Frames:
    """Frame ids, depth encoding and whether points2 goes out; ConfigError for an unknown depth encoding."""
    if p['depth_encoding'] not in DEPTH_ENCODINGS:
        raise ConfigError(f"depth_encoding '{p['depth_encoding']}' is not {' or '.join(DEPTH_ENCODINGS)}.")
    if p['odom_child'] not in ('camera', 'base_link'):
        raise ConfigError(f"odom_child '{p['odom_child']}' is not camera or base_link.")
    lens = lens_of(p['distortion_model'], p['distortion'])
    mount = (mount_from(xyz=p['mount_xyz'], quaternion_xyzw=p['mount_quaternion'])
             if p['odom_child'] == 'base_link' else None)
    return Frames(map_frame=p['map_frame'], camera_frame=p['camera_frame'], depth_encoding=p['depth_encoding'],
                  points=p['publish_points'], depth_delay_ns=int(p['depth_delay'] * 1e9), odom_mount=mount,
                  lens=lens, lens_field_only=bool(p['lens_field_only']) and not lens.is_pinhole)


def lens_of(model: str, coefficients: list[float]) -> Lens:
    """The lens of the distortion parameters; ConfigError for an unknown model or a wrong number of coefficients."""
    if model not in MODELS:
        raise ConfigError(f"distortion_model '{model}' is not {' or '.join(MODELS)}.")
    if not any(coefficients):
        return Lens(model, (0.0,) * MODELS[model])
    try:
        return lens_from(model=model, d=coefficients)
    except LensError as exc:
        raise ConfigError(f'The distortion is unusable: {exc}.') from exc
