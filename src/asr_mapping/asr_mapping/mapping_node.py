"""Mapping node: RGB-D frames in, voxel occupancy and Gaussian surfel map out.

Subscribes to colour (rgb8/bgra8/...), depth (16UC1 mm or 32FC1 m), camera info
(any resolution) and the camera pose, matched by stamp. Each frame is queued and
integrated by a timer, so slow mapping never blocks the subscriptions. Publishes
occupied and free voxels, frontiers, ROIs and the Gaussians as PointCloud2 with named fields
(reliable, transient local) and a map_updated message with the frame count. The
score_viewpoints service scores candidate camera poses against the map (ROI ids
refer to the latest rois cloud); save_map writes the Gaussians as a 3DGS PLY and
the voxel grid.
"""

from __future__ import annotations

import sys
import time
from collections import deque
from pathlib import Path

import numpy as np
import torch
from asr_msgs.msg import MapUpdated
from asr_msgs.srv import SaveMap, ScoreViewpoints
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from sensor_msgs.msg import CameraInfo, Image, PointCloud2, PointField
from std_msgs.msg import Header

from asr_mapping.clouds import FLOAT32, Cloud, map_clouds
from asr_mapping.frames import Frame, FrameAssembler, FrameError, ImageFields
from asr_mapping.ply import write_ply
from asr_mapping.rois import Rois
from asr_mapping.scoring import ScoringConfig, score_viewpoints
from asr_mapping.surfel_map import MapConfig, SurfelMap
from asr_mapping.voxels import Pinhole, VoxelMap
from asr_sim_bridge import node_runtime
from asr_sim_bridge.node_params import Param, declare
from asr_sim_bridge.ros_convert import pose_from_msg
from asr_sim_bridge.sim.geometry import rotation_from_quaternion

PARAMS = {
    'resolution': Param(0.3, 'voxel size, metres'),
    'train_width': Param(64, 'training resolution of the surfel map'), 'train_height': Param(64, ''),
    'iterations': Param(3, 'optimisation steps per frame'), 'history': Param(1, 'history frames per step'),
    'spawn_spacing': Param(0.04, 'voxel-downsampling of new surfels, metres'),
    'device': Param('auto', 'torch device: auto (CUDA when present), cpu or cuda[:N]'),
    'max_pose_age': Param(0.05, 'seconds a pose may be away from its frame'),
    'map_frame': Param('map', ''),
    'colour_topic': Param('rgb/image_raw', ''), 'depth_topic': Param('depth_to_rgb/image_raw', ''),
    'info_topic': Param('rgb/camera_info', ''), 'pose_topic': Param('camera_pose', ''),
    'occupancy_topic': Param('occupancy', ''), 'free_space_topic': Param('free_space', ''),
    'frontiers_topic': Param('frontiers', ''),
    'rois_topic': Param('rois', ''), 'gaussians_topic': Param('gaussians', ''),
    'updated_topic': Param('map_updated', ''), 'save_service': Param('save_map', ''),
    'score_service': Param('score_viewpoints', ''),
    'gaussians_every': Param(5, 'publish the Gaussians cloud every N frames (and on saving): it is large'),
    'scoring_width': Param(32, 'render and ray grid of the viewpoint scoring'), 'scoring_height': Param(32, ''),
    'depth_max': Param(4.0, 'depth range of the camera, metres (confidence and scoring)'),
}


def _stamp_ns(header: Header) -> int:
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def _fields(msg: Image) -> ImageFields:
    return ImageFields(msg.encoding, msg.width, msg.height, msg.step, bytes(msg.data), bool(msg.is_bigendian))


class MappingNode(Node):
    """Holds the maps and their topics; the algorithms live in the core modules."""

    def __init__(self) -> None:
        super().__init__('mapping')
        self.p = p = declare(self, PARAMS)
        self.voxels = VoxelMap(resolution=p['resolution'])
        config = MapConfig(train_width=p['train_width'], train_height=p['train_height'], iterations=p['iterations'],
                           history=p['history'], spawn_spacing=p['spawn_spacing'], depth_max=p['depth_max'])
        self.scoring = ScoringConfig(width=p['scoring_width'], height=p['scoring_height'], depth_max=p['depth_max'])
        device = ('cuda' if torch.cuda.is_available() else 'cpu') if p['device'] == 'auto' else p['device']
        self.surfels = SurfelMap(config, device=device)
        self._assembler = FrameAssembler(max_pose_age_ns=int(p['max_pose_age'] * 1e9))
        self._queue: deque[Frame] = deque()
        self.frames, self.dropped, self._last_stamp, self._last_seconds = 0, 0, None, 0.0
        self._camera: tuple[tuple[float, float, float, float], tuple[int, int]] | None = None
        self._rois = Rois(np.zeros((0, 3), np.int64), np.zeros((0, 3)), np.zeros(0, np.uint8))
        sensors = node_runtime.reliable_latched(200)
        self.create_subscription(Image, p['colour_topic'], lambda m: self._add('colour', m.header, _fields(m)), sensors)
        self.create_subscription(Image, p['depth_topic'], lambda m: self._add('depth', m.header, _fields(m)), sensors)
        self.create_subscription(CameraInfo, p['info_topic'], self._on_info, sensors)
        self.create_subscription(PoseStamped, p['pose_topic'], self._on_pose, sensors)
        latched = node_runtime.reliable_latched(1)
        self._clouds = {k: self.create_publisher(PointCloud2, p[f'{k}_topic'], latched)
                        for k in ('occupancy', 'free_space', 'frontiers', 'rois', 'gaussians')}
        self._updated = self.create_publisher(MapUpdated, p['updated_topic'], latched)
        self.create_service(SaveMap, p['save_service'], self._on_save)
        self.create_service(ScoreViewpoints, p['score_service'], self._on_score)
        self.create_timer(0.01, self._on_tick)
        self.get_logger().info(f"Mapping at {p['resolution']} m voxels, surfels at {p['train_width']}x{p['train_height']} "
                               f"on {device}")

    def on_stop(self, _executor) -> None:
        """The last maps still in flight to a slower subscriber (the recorder) are delivered before exit."""
        if not node_runtime.flush([*self._clouds.values(), self._updated], timeout_s=30.0):
            self.get_logger().warning('Not every subscriber acknowledged the last maps before shutdown')

    def _on_info(self, msg: CameraInfo) -> None:
        self._assembler.add('info', _stamp_ns(msg.header), (tuple(msg.k), (msg.width, msg.height)))

    def _on_pose(self, msg: PoseStamped) -> None:
        o, q = msg.pose.position, msg.pose.orientation
        try:
            rotation = rotation_from_quaternion(np.array([q.x, q.y, q.z, q.w]))
        except ValueError as exc:
            self.dropped += 1
            return self.get_logger().error(f'Dropped a pose: {exc}.')
        self._add('pose', msg.header, (rotation, np.array([o.x, o.y, o.z])))

    def _add(self, kind: str, header: Header, value) -> None:
        for result in self._assembler.add(kind, _stamp_ns(header), value):
            if isinstance(result, FrameError):
                self.dropped += 1
                self.get_logger().error(f'Dropped a frame: {result}.')
            else:
                self._queue.append(result)

    def _on_tick(self) -> None:
        if not self._queue:
            return
        frame = self._queue.popleft()
        start = time.perf_counter()
        fx, fy, cx, cy = frame.intrinsics
        self.voxels.integrate(frame.depth, Pinhole(fx, fy, cx, cy), frame.rotation, frame.position)
        self.surfels.add_frame(frame.rgb, frame.depth, frame.intrinsics, frame.rotation, frame.position)
        self.frames += 1
        self._last_stamp = frame.stamp_ns
        self._camera = (frame.intrinsics, (frame.rgb.shape[1], frame.rgb.shape[0]))
        self._publish(time.perf_counter() - start)

    def _publish(self, seconds: float, *, with_gaussians: bool = False) -> None:
        self._last_seconds = seconds
        header = Header(frame_id=self.p['map_frame'])
        header.stamp.sec, header.stamp.nanosec = divmod(self._last_stamp or 0, 1_000_000_000)
        maps = map_clouds(self.voxels, self.surfels.surfels())
        self._rois = maps.rois
        every = max(self.p['gaussians_every'], 1)
        for name, cloud in maps.clouds.items():
            if name != 'gaussians' or with_gaussians or (self.frames - 1) % every == 0:
                self._clouds[name].publish(self._cloud_msg(cloud, header))
        self._updated.publish(MapUpdated(
            header=header, frames_integrated=self.frames, frames_dropped=self.dropped, num_gaussians=maps.num_gaussians,
            num_occupied=maps.num_occupied, num_free=maps.num_free, num_frontiers=maps.num_frontiers,
            num_rois=maps.num_rois, update_time=seconds))

    @staticmethod
    def _cloud_msg(cloud: Cloud, header: Header) -> PointCloud2:
        fields = [PointField(name=n, offset=o, datatype=FLOAT32, count=1) for n, o in cloud.fields]
        return PointCloud2(header=header, height=1, width=cloud.count, fields=fields, is_bigendian=False,
                           point_step=cloud.point_step, row_step=cloud.point_step * cloud.count, data=cloud.data,
                           is_dense=True)

    def _on_score(self, request: ScoreViewpoints.Request, response: ScoreViewpoints.Response) -> ScoreViewpoints.Response:
        response.frames_integrated = self.frames
        if self.frames < request.frames_required or self._camera is None:
            response.message = f'the map holds {self.frames} frames, {max(request.frames_required, 1)} required'
            return response
        try:
            poses = [pose_from_msg(m) for m in request.candidate_poses]
            if not all(np.all(np.isfinite(p.position)) for p in poses):
                raise ValueError('NaN or infinite position')
        except ValueError as exc:
            response.message = f'a candidate pose is invalid: {exc}'
            self.get_logger().error(f'Refused to score: {response.message}.')
            return response
        start = time.perf_counter()
        intrinsics, size = self._camera
        scores = score_viewpoints(self.voxels, self.surfels.surfels(), self._rois, poses, intrinsics=intrinsics, size=size,
                                  config=self.scoring)
        response.visible_frontiers = scores.visible_frontiers.astype(np.uint32).tolist()
        response.unexplored_share = scores.unexplored_share.astype(np.float32).tolist()
        response.confidence_sum = scores.confidence_sum.astype(np.float32).tolist()
        response.opacity_sum = scores.opacity_sum.astype(np.float32).tolist()
        response.exploitation = scores.exploitation.astype(np.float32).tolist()
        response.roi_ids = np.concatenate([np.zeros(0, np.uint32), *scores.roi_ids]).astype(np.uint32).tolist()
        response.roi_offsets = np.cumsum([0] + [len(ids) for ids in scores.roi_ids]).astype(np.uint32).tolist()
        response.image_pixels = self.scoring.width * self.scoring.height
        response.scoring_time = time.perf_counter() - start
        response.success, response.message = True, f'scored {len(poses)} candidates'
        return response

    def _on_save(self, request: SaveMap.Request, response: SaveMap.Response) -> SaveMap.Response:
        folder = Path(request.directory or '.')
        try:
            folder.mkdir(parents=True, exist_ok=True)
            ply = write_ply(self.surfels.surfels(), folder / 'map.ply')
            grid = folder / 'voxels.npz'
            np.savez_compressed(grid, log_odds=self.voxels.log_odds, observed=self.voxels.observed,
                                origin=self.voxels.origin, resolution=self.voxels.resolution)
        except OSError as exc:
            response.success, response.message = False, f'Cannot save the map in {folder}: {exc.strerror}'
            self.get_logger().error(response.message)
            return response
        response.success, response.message, response.files = True, f'saved {self.frames} frames', [str(ply), str(grid)]
        if self.frames:
            self._publish(self._last_seconds, with_gaussians=True)  # the saved map is also the last one on the topics
        self.get_logger().info(f'Saved the map: {ply}, {grid}')
        return response


def main(args: list[str] | None = None) -> int:
    return node_runtime.run_node(args, executable='mapping', summary=__doc__.strip(), params=PARAMS, factory=MappingNode)


if __name__ == '__main__':
    sys.exit(main())
