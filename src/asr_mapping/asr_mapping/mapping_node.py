"""Mapping node: RGB-D frames in, voxel occupancy and Gaussian surfel map out.

Subscribes to colour (rgb8/bgra8/...), depth (16UC1 mm or 32FC1 m), camera info
(any resolution) and the camera pose, paired by stamp in any arrival order. Complete
frames are integrated by a timer, so slow mapping never blocks the subscriptions.
Publishes occupied and free voxels, frontiers, ROIs and the Gaussians as PointCloud2
with named fields (reliable, transient local) and a map_updated message with the frame
count and the episode id. A status of the bridge (episode_status) that names a new
episode starts an empty map. The score_viewpoints service scores candidate camera poses against the map (ROI
ids refer to the latest rois cloud); save_map writes the Gaussians as a 3DGS PLY and
the voxel grid.
"""

from __future__ import annotations

import sys
import time

from asr_msgs.msg import EpisodeStatus, MapUpdated
from asr_msgs.srv import SaveMap, ScoreViewpoints
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CameraInfo, Image, PointCloud2

from asr_common import names, node_runtime
from asr_common.errors import ConfigError
from asr_common.node_params import declare
from asr_common.threads import limit_threads, resolve
from asr_mapping.mapping_core import MapOutput, MappingCore
from asr_mapping.params import PARAMS, mapping_config


def sensor_qos(kind: str) -> QoSProfile:
    """A subscription's QoS: latched for the simulator, bags and our pose node, reliable or best effort for a driver."""
    if kind == 'latched':
        return node_runtime.reliable_latched(200)
    if kind in ('reliable', 'best_effort'):
        policy = ReliabilityPolicy.RELIABLE if kind == 'reliable' else ReliabilityPolicy.BEST_EFFORT
        return QoSProfile(depth=30, reliability=policy)
    raise ConfigError(f"sensor_qos '{kind}' is not latched, reliable or best_effort.")


class MappingNode(Node):
    """Holds the mapping core and its topics; the work per message lives in mapping_core."""

    def __init__(self) -> None:
        super().__init__('mapping')
        self.p = p = declare(self, PARAMS)
        threads = limit_threads(resolve(p['threads'], spare=1))
        self.core = MappingCore(mapping_config(p))
        sensors, poses = sensor_qos(p['sensor_qos']), sensor_qos(p['pose_qos'])
        for kind, topic, kind_type in (('colour', 'colour_topic', Image), ('depth', 'depth_topic', Image),
                                       ('info', 'info_topic', CameraInfo), ('pose', 'pose_topic', PoseStamped)):
            qos = poses if kind == 'pose' else sensors
            self.create_subscription(kind_type, p[topic], lambda m, k=kind: self._on_part(k, m), qos)
        self.create_subscription(EpisodeStatus, p['status_topic'], self._on_status, node_runtime.reliable_latched(100))
        latched = node_runtime.reliable_latched(1)
        self._clouds = {k: self.create_publisher(PointCloud2, p[f'{k}_topic'], latched) for k in names.CLOUDS}
        # Small and one per frame: a late subscriber (the recorder discovers publishers on a timer) gets the
        # updates it missed, not only the last; with a history of one it lost the first frame's update.
        self._updated = self.create_publisher(MapUpdated, p['updated_topic'], node_runtime.reliable_latched(100))
        self.create_service(SaveMap, p['save_service'], self._on_save)
        self.create_service(ScoreViewpoints, p['score_service'], self._on_score)
        self.create_timer(0.01, self._on_tick)
        surfels = f"{p['train_width']}x{p['train_height']}"
        self.get_logger().info(f"Mapping at {p['resolution']} m voxels, surfels at {surfels} "
                               f'on {self.core.mapper.device} ({threads} threads)'
                               + (f", up to {p['idle_steps']} idle steps a keyframe" if p['idle_steps'] else ''))

    def on_stop(self, _executor) -> None:
        """The last maps still in flight to a slower subscriber (the recorder) are delivered before exit."""
        if not node_runtime.flush([*self._clouds.values(), self._updated]):
            self.get_logger().warning('Not every subscriber acknowledged the last maps before shutdown')

    def _on_part(self, kind: str, msg) -> None:
        try:
            self._report(self.core.add(kind, msg, now_ns=time.monotonic_ns()))
        except ValueError as exc:  # its frame is dropped, and counted, when no other pose is near enough
            self.get_logger().error(f'Dropped a {kind} message: {exc}.')

    def _on_status(self, msg: EpisodeStatus) -> None:
        node_runtime.write_log(self, self.core.on_status(msg))

    def _report(self, reasons: list[str]) -> None:
        for reason in reasons:
            self.get_logger().error(f'Dropped a frame: {reason}.')
        update = self.core.drop_update() if reasons else self.core.skip_update()
        if update is not None:
            self._updated.publish(update)

    def _on_tick(self) -> None:
        if self.core.waiting:
            self._report(self.core.expire(now_ns=time.monotonic_ns()))
        if self.core.ready:
            self._publish(self.core.integrate_next())
        else:
            self.core.idle_step()

    def _publish(self, output: MapOutput) -> None:
        for name, msg in output.clouds.items():
            self._clouds[name].publish(msg)
        self._updated.publish(output.updated)

    def _on_score(self, request: ScoreViewpoints.Request, _response) -> ScoreViewpoints.Response:
        response = self.core.score(request)
        if not response.success:
            self.get_logger().warning(f'Refused to score: {response.message}.')
        return response

    def _on_save(self, request: SaveMap.Request, _response) -> SaveMap.Response:
        response, output = self.core.save(request.directory)
        if not response.success:
            self.get_logger().error(response.message)
            return response
        if output is not None:
            self._publish(output)  # the saved map is also the last one on the topics
        idle = f' ({self.core.idle_steps} idle steps taken)' if self.p['idle_steps'] else ''
        self.get_logger().info(f"Saved the map: {', '.join(response.files)}{idle}")
        return response


def main(args: list[str] | None = None) -> int:
    return node_runtime.run_node(args, executable='mapping', summary=__doc__.strip(), params=PARAMS,
                                 factory=MappingNode)


if __name__ == '__main__':
    sys.exit(main())
