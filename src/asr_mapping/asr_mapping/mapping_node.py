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
from asr_msgs.msg import MapUpdated
from asr_msgs.srv import SaveMap, ScoreViewpoints
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from sensor_msgs.msg import CameraInfo, Image, PointCloud2
from std_msgs.msg import Header

from asr_common.threads import limit_threads, resolve
from asr_mapping import map_messages
from asr_mapping.frames import Frame, FrameAssembler, FrameError
from asr_mapping.mapper import Mapper, MapperConfig
from asr_mapping.scoring import ScoringConfig
from asr_mapping.surfel_map import MapConfig
from asr_sim_bridge import node_runtime
from asr_sim_bridge.node_params import Param, declare
from asr_sim_bridge.ros_convert import pose_from_msg

PARAMS = {
    'resolution': Param(0.3, 'voxel size, metres'),
    'train_width': Param(64, 'training resolution of the surfel map'), 'train_height': Param(64, ''),
    'iterations': Param(3, 'optimisation steps per frame'), 'history': Param(1, 'history frames per step'),
    'spawn_spacing': Param(0.04, 'voxel-downsampling of new surfels, metres'),
    'device': Param('auto', 'torch device: auto (CUDA when present), cpu or cuda[:N]'),
    'max_pose_age': Param(0.05, 'seconds a pose may be away from its frame'),
    'sync_slop': Param(0.01, 'seconds depth and camera info may be away from the colour image they pair with'),
    'sync_timeout': Param(5.0, 'seconds a frame waits for its missing parts before it is dropped'),
    'threads': Param(0, 'torch, OpenMP and BLAS threads (0: every core but one, which the bridge renders on)'),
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



def mapper_config(p: dict) -> MapperConfig:
    """The core's configuration from the node's parameters (the headless runner reads the same YAML)."""
    surfels = MapConfig(train_width=p['train_width'], train_height=p['train_height'], iterations=p['iterations'],
                        history=p['history'], spawn_spacing=p['spawn_spacing'], depth_max=p['depth_max'])
    scoring = ScoringConfig(width=p['scoring_width'], height=p['scoring_height'], depth_max=p['depth_max'])
    return MapperConfig(p['resolution'], surfels, scoring, p['device'])


def publish_gaussians(frames: int, every: int) -> bool:
    """Whether the update after ``frames`` frames carries the (large) Gaussians cloud."""
    return (frames - 1) % max(every, 1) == 0


class MappingNode(Node):
    """Holds the mapper and its topics; the algorithms live in the core modules."""

    def __init__(self) -> None:
        super().__init__('mapping')
        self.p = p = declare(self, PARAMS)
        threads = limit_threads(resolve(p['threads'], spare=1))
        self.mapper = Mapper(mapper_config(p))
        self._assembler = FrameAssembler(max_pose_age_ns=int(p['max_pose_age'] * 1e9), slop_ns=int(p['sync_slop'] * 1e9),
                                         hold_ns=int(p['sync_timeout'] * 1e9))
        self._queue: deque[Frame] = deque()
        self.dropped, self._last_stamp, self._last_seconds = 0, None, 0.0
        self._last_update: MapUpdated | None = None
        sensors = node_runtime.reliable_latched(200)
        fields = map_messages.image_fields
        self.create_subscription(Image, p['colour_topic'], lambda m: self._add('colour', m.header, fields(m)), sensors)
        self.create_subscription(Image, p['depth_topic'], lambda m: self._add('depth', m.header, fields(m)), sensors)
        self.create_subscription(CameraInfo, p['info_topic'], self._on_info, sensors)
        self.create_subscription(PoseStamped, p['pose_topic'], self._on_pose, sensors)
        latched = node_runtime.reliable_latched(1)
        self._clouds = {k: self.create_publisher(PointCloud2, p[f'{k}_topic'], latched) for k in map_messages.CLOUD_NAMES}
        self._updated = self.create_publisher(MapUpdated, p['updated_topic'], latched)
        self.create_service(SaveMap, p['save_service'], self._on_save)
        self.create_service(ScoreViewpoints, p['score_service'], self._on_score)
        self.create_timer(0.01, self._on_tick)
        self.get_logger().info(f"Mapping at {p['resolution']} m voxels, surfels at {p['train_width']}x{p['train_height']} "
                               f"on {self.mapper.device} ({threads} threads)")

    @property
    def frames(self) -> int:
        return self.mapper.frames

    def on_stop(self, _executor) -> None:
        """The last maps still in flight to a slower subscriber (the recorder) are delivered before exit."""
        if not node_runtime.flush([*self._clouds.values(), self._updated], timeout_s=30.0):
            self.get_logger().warning('Not every subscriber acknowledged the last maps before shutdown')

    def _on_info(self, msg: CameraInfo) -> None:
        self._add('info', msg.header, (tuple(msg.k), (msg.width, msg.height)))

    def _on_pose(self, msg: PoseStamped) -> None:
        try:
            pose = map_messages.camera_pose(msg.pose)
        except ValueError as exc:  # its frame is dropped, and counted, when no other pose is near enough
            return self.get_logger().error(f'Dropped a pose: {exc}.')
        self._add('pose', msg.header, pose)

    def _add(self, kind: str, header: Header, value) -> None:
        self._take(self._assembler.add(kind, map_messages.stamp_ns(header), value, now_ns=time.monotonic_ns()))

    def _take(self, results: list[Frame | FrameError]) -> None:
        for result in results:
            if isinstance(result, FrameError):
                self.dropped += 1
                self.get_logger().error(f'Dropped a frame: {result}.')
                self._report_drop()
            else:
                self._queue.append(result)

    def _on_tick(self) -> None:
        if self._assembler.pending:
            self._take(self._assembler.expire(now_ns=time.monotonic_ns()))
        if not self._queue:
            return
        frame = self._queue.popleft()
        start = time.perf_counter()
        self.mapper.integrate(frame)
        self._last_stamp = frame.stamp_ns
        self._publish(time.perf_counter() - start)

    def _publish(self, seconds: float, *, with_gaussians: bool = False) -> None:
        self._last_seconds = seconds
        clouds, updated = map_messages.map_messages(
            self.mapper.clouds(), header=map_messages.map_header(self._last_stamp, self.p['map_frame']),
            frames=self.frames, dropped=self.dropped, seconds=seconds,
            with_gaussians=with_gaussians or publish_gaussians(self.frames, self.p['gaussians_every']))
        for name, msg in clouds.items():
            self._clouds[name].publish(msg)
        self._updated.publish(updated)
        self._last_update = updated

    def _report_drop(self) -> None:
        """map_updated counts the dropped frame, so that whoever waits for a frame count is not kept waiting."""
        if self._last_update is None:
            self._last_update = MapUpdated(header=map_messages.map_header(None, self.p['map_frame']))
        self._last_update.frames_dropped = self.dropped
        self._updated.publish(self._last_update)

    def _on_score(self, request: ScoreViewpoints.Request, response: ScoreViewpoints.Response) -> ScoreViewpoints.Response:
        response.frames_integrated = self.frames
        if self.frames + self.dropped < request.frames_required or self.mapper.camera is None:
            response.message = (f'the map holds {self.frames} frames ({self.dropped} dropped), '
                                f'{max(request.frames_required, 1)} required')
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
        scores = self.mapper.score(poses)
        scoring = self.mapper.config.scoring
        return map_messages.fill_scores(response, scores, pixels=scoring.width * scoring.height,
                                        seconds=time.perf_counter() - start)

    def _on_save(self, request: SaveMap.Request, response: SaveMap.Response) -> SaveMap.Response:
        folder = Path(request.directory or '.')
        try:
            files = self.mapper.save(folder)
        except OSError as exc:
            response.success, response.message = False, f'Cannot save the map in {folder}: {exc.strerror}'
            self.get_logger().error(response.message)
            return response
        response.success, response.message, response.files = True, f'saved {self.frames} frames', [str(f) for f in files]
        if self.frames:
            self._publish(self._last_seconds, with_gaussians=True)  # the saved map is also the last one on the topics
        self.get_logger().info(f"Saved the map: {', '.join(response.files)}")
        return response


def main(args: list[str] | None = None) -> int:
    return node_runtime.run_node(args, executable='mapping', summary=__doc__.strip(), params=PARAMS, factory=MappingNode)


if __name__ == '__main__':
    sys.exit(main())
