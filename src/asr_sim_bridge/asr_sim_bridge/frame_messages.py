"""The bridge's outgoing messages for one frame and for the episode status.

Shared by the bridge node (which publishes them) and the headless runner (which
writes them to its bag), so both produce the same bytes for the same frame.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from asr_msgs.msg import EpisodeStatus
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, PointCloud2, PointField
from std_msgs.msg import Header

from asr_common.camera_mount import Mount, base_in_map
from asr_common.geometry import Pose
from asr_common.lens import PINHOLE, Lens, distort, field
from asr_common.ros_convert import camera_info_msg, image_msg, ns_of_time, pose_msg, time_of_ns
from asr_sim_bridge.sim.camera import CameraModel, RgbdFrame
from asr_sim_bridge.sim.episode import SimRobot
from asr_sim_bridge.sim.kinect import POINT_FIELDS, depth_image, organised_cloud


class Frames(NamedTuple):
    """Frame ids and the depth encoding of the bridge's output."""

    map_frame: str = 'map'
    camera_frame: str = 'rgb_camera_link'
    depth_encoding: str = '16UC1'
    points: bool = True
    depth_delay_ns: int = 0  # the driver stamps depth apart from colour: depth and its info this much later
    odom_mount: Mount | None = None  # odometry of the base that carries the camera on this mount (else the camera's)
    lens: Lens = PINHOLE  # the images go out through it, its model and coefficients in camera_info
    lens_field_only: bool = False  # instead: undistorted, depth 0 outside the lens's field, no lens in camera_info


def cloud_msg(cloud: np.ndarray, header) -> PointCloud2:
    """The Azure Kinect driver's organised points2 cloud from a structured array laid out as sim.kinect.POINT_DTYPE."""
    height, width = cloud.shape
    fields = [PointField(name=f.name, offset=f.offset, datatype=f.datatype, count=f.count) for f in POINT_FIELDS]
    return PointCloud2(header=header, height=height, width=width, fields=fields, is_bigendian=False,
                       point_step=cloud.dtype.itemsize, row_step=cloud.dtype.itemsize * width,
                       data=cloud.tobytes(), is_dense=False)


def _later(stamp, delay_ns: int):
    if not delay_ns:
        return stamp
    return time_of_ns(ns_of_time(stamp) + delay_ns)


def _with_lens(info: CameraInfo, lens: Lens) -> CameraInfo:
    info.distortion_model, info.d = lens.model, list(lens.coefficients)
    return info


def frame_messages(frame: RgbdFrame, *, pose: Pose, velocity: np.ndarray, stamp, model: CameraModel,
                   frames: Frames = Frames()) -> dict[str, object]:
    """Messages of one frame by output name: colour, colour_info, depth, depth_info, points, pose, odom, clock."""
    camera = Header(stamp=stamp, frame_id=frames.camera_frame)
    depth_camera = Header(stamp=_later(stamp, frames.depth_delay_ns), frame_id=frames.camera_frame)
    world = Header(stamp=stamp, frame_id=frames.map_frame)
    k, lens = model.intrinsics, frames.lens
    if frames.lens_field_only:
        rgb, depth, lens = frame.rgb, np.where(field(k, lens), frame.depth, np.float32(0.0)), PINHOLE
    else:
        rgb = distort(frame.rgb, k, lens, nearest=False)
        depth = distort(frame.depth, k, lens, nearest=True)  # a ray's depth moves with it, never with a neighbour's
    if model.colour_encoding == 'bgra8':
        colour = np.dstack([rgb[..., ::-1], np.full(depth.shape, 255, np.uint8)])
    else:
        colour = rgb
    out: dict[str, object] = {
        'clock': Clock(clock=stamp),
        'colour': image_msg(colour, model.colour_encoding, camera),
        'colour_info': _with_lens(camera_info_msg(k, camera), lens),
        'depth': image_msg(depth_image(depth, frames.depth_encoding), frames.depth_encoding, depth_camera),
        'depth_info': _with_lens(camera_info_msg(k, depth_camera), lens),
    }
    if frames.points:  # the driver computes its cloud from calibrated rays: the true geometry
        out['points'] = cloud_msg(organised_cloud(frame.depth, frame.rgb, k), camera)
    out['pose'] = PoseStamped(header=world, pose=pose_msg(pose))
    if frames.odom_mount is None:
        odom = Odometry(header=world, child_frame_id=frames.camera_frame)
        odom.pose.pose = out['pose'].pose
    else:
        odom = Odometry(header=Header(stamp=stamp, frame_id='odom'), child_frame_id='base_link')
        odom.pose.pose = pose_msg(base_in_map(pose, frames.odom_mount))
    odom.twist.twist.linear.x, odom.twist.twist.linear.y, odom.twist.twist.linear.z = (float(v) for v in velocity)
    out['odom'] = odom
    return out


def status_message(robot: SimRobot, *, stamp, map_frame: str, episode_id: str, scene: str, seed: int, moving: bool,
                   outcome: int, motions: int, message: str) -> EpisodeStatus:
    """The episode status the bridge publishes on every frame and motion outcome."""
    done = robot.budget_left <= 0
    return EpisodeStatus(
        header=Header(stamp=stamp, frame_id=map_frame), episode_id=episode_id, scene=scene, seed=seed,
        frames_used=robot.frames_used, frame_budget=robot.frame_budget, path_length=robot.path_length,
        done=done, done_reason=EpisodeStatus.REASON_BUDGET if done else EpisodeStatus.REASON_RUNNING,
        motion=EpisodeStatus.MOTION_MOVING if moving else EpisodeStatus.MOTION_IDLE,
        last_outcome=outcome, motions=motions, message=message)
