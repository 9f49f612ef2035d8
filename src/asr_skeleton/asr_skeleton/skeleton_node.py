"""Skeleton node: on each decision request, the graph of free space with scored candidate viewpoints.

Keeps the mapping node's latest clouds (occupied and free voxels, frontiers, ROIs,
Gaussians) and the camera trajectory. A decision request waits until map_updated
holds the frames it asks for; then the node extracts the skeleton graph, samples
candidates, has the mapping node score them (score_viewpoints), clusters and links
them, and publishes the graph (asr_msgs/TopoGraph), the BEV image and a MarkerArray.
A map that never comes, a scoring service that is down or slow, an empty map or a
robot outside free space give a graph marked partial with the reason, never a hang.
"""

from __future__ import annotations

import sys
import time
from collections import deque

import numpy as np
from asr_msgs.msg import BevImage, DecisionRequest, MapUpdated, TopoGraph
from asr_msgs.srv import ScoreViewpoints
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header
from visualization_msgs.msg import MarkerArray

from asr_common.sync import Dropped, Matched, StampSync
from asr_common.threads import limit_threads, resolve
from asr_sim_bridge import node_runtime
from asr_sim_bridge.node_params import Param, declare
from asr_sim_bridge.ros_convert import pose_from_msg, pose_msg
from asr_mapping.map_messages import CLOUD_NAMES, stamp_ns
from asr_skeleton import messages
from asr_skeleton.candidates import CandidateConfig
from asr_skeleton.topology import GraphKind, Prepared, Profile, TopologyConfig, finish, prepare

PARAMS = {
    'resolution': Param(0.3, "voxel size of the mapping node's grid, metres"),
    'graph_kind': Param('skeleton3d', 'skeleton3d (the paper) or voronoi2d (the ablation)'),
    'profile': Param('free_flying', 'free_flying keeps every node; ground keeps those in the height band'),
    'height_min': Param(0.3, 'ground profile: lowest node above the floor, metres'),
    'height_max': Param(1.8, 'ground profile: highest node above the floor, metres'),
    'spacing': Param(1.0, 'metres between nodes along a long branch'),
    'candidates': Param(100, 'candidates sampled per step (ActiveGS: 100, of which 30 ROI-driven)'),
    'jaccard': Param(0.5, 'Jaccard similarity at which two candidates merge'),
    'min_for_merging': Param(10, 'no merging below this many candidates'),
    'bev_size': Param(128, 'BEV image width and height, pixels'),
    'scoring_timeout': Param(30.0, 'seconds to wait for the scoring service'),
    'map_timeout': Param(120.0, 'seconds a request may wait for the map to hold its frames'),
    'sync_timeout': Param(5.0, 'seconds a map update waits for its clouds (any arrival order) before it is dropped'),
    'threads': Param(1, 'torch, OpenMP and BLAS threads (the skeleton is light next to the mapping)'),
    'seed': Param(0, 'seed of the candidate sampling'),
    'map_frame': Param('map', ''),
    'request_topic': Param('decision_request', ''), 'updated_topic': Param('map_updated', ''),
    'occupancy_topic': Param('occupancy', ''), 'free_space_topic': Param('free_space', ''),
    'frontiers_topic': Param('frontiers', ''), 'rois_topic': Param('rois', ''), 'gaussians_topic': Param('gaussians', ''),
    'pose_topic': Param('camera_pose', ''), 'score_service': Param('score_viewpoints', ''),
    'graph_topic': Param('graph', ''), 'bev_topic': Param('bev', ''), 'markers_topic': Param('graph_markers', ''),
}
CLOUDS = CLOUD_NAMES
MAP_CLOUDS = CLOUDS[:-1]  # published with every map update and carrying its stamp; the Gaussians only every few


def topology_config(p: dict) -> TopologyConfig:
    """The core's configuration from the node's parameters (the headless runner reads the same YAML)."""
    return TopologyConfig(
        kind=GraphKind(p['graph_kind']), profile=Profile(p['profile']), spacing=p['spacing'],
        height_band=(p['height_min'], p['height_max']),
        candidates=CandidateConfig(count=p['candidates'], jaccard=p['jaccard'], min_for_merging=p['min_for_merging']))


class SkeletonNode(Node):
    """Holds the latest maps and the requests in order; the algorithms live in the core modules."""

    def __init__(self) -> None:
        super().__init__('skeleton')
        self.p = p = declare(self, PARAMS)
        limit_threads(resolve(p['threads']))
        self.config = topology_config(p)
        self._rng = np.random.default_rng(p['seed'])
        self.clouds: dict[str, PointCloud2] = {}  # of the latest complete map update, and the latest Gaussians
        self.update: MapUpdated | None = None  # the latest complete map update
        self._latest_frames = 0  # the latest map update's frame count, complete or not
        # An update and its clouds come on five topics in any order: they pair by stamp, the newest complete set wins.
        self._maps = StampSync(pivot='updated', tolerances={name: 0 for name in MAP_CLOUDS},
                               hold_ns=int(p['sync_timeout'] * 1e9), latest_only=True,
                               labels={'updated': 'map update', **{n: f'{n} cloud' for n in MAP_CLOUDS}})
        self.trajectory: list[np.ndarray] = []
        self.queue: deque[DecisionRequest] = deque()  # answered in order; the head waits for its map
        self._head_since = 0.0
        self._scoring = None
        latched = node_runtime.reliable_latched(1)
        deep = node_runtime.reliable_latched(100)
        for name in CLOUDS:
            self.create_subscription(PointCloud2, p[f'{name}_topic'], lambda m, n=name: self._on_cloud(n, m), latched)
        self.create_subscription(MapUpdated, p['updated_topic'], self._on_update, latched)
        self.create_subscription(PoseStamped, p['pose_topic'], self._on_pose, deep)
        self.create_subscription(DecisionRequest, p['request_topic'], self._on_request, deep)
        self._client = self.create_client(ScoreViewpoints, p['score_service'])
        self._graph_pub = self.create_publisher(TopoGraph, p['graph_topic'], latched)
        self._bev_pub = self.create_publisher(BevImage, p['bev_topic'], latched)
        self._marker_pub = self.create_publisher(MarkerArray, p['markers_topic'], latched)
        self.create_timer(0.5, self._check_timeouts)
        self.get_logger().info(f"Skeleton graphs ({p['graph_kind']}, {p['profile']}) at {p['resolution']} m voxels")

    def on_stop(self, _executor) -> None:
        """The last graph, BEV and markers still in flight to a slower subscriber are delivered before exit."""
        if not node_runtime.flush([self._graph_pub, self._bev_pub, self._marker_pub], timeout_s=30.0):
            self.get_logger().warning('Not every subscriber acknowledged the last graph before shutdown')

    def _on_cloud(self, name: str, msg: PointCloud2) -> None:
        if name in MAP_CLOUDS:
            return self._on_map(self._maps.add(name, stamp_ns(msg.header), msg, now_ns=time.monotonic_ns()))
        self.clouds[name] = msg
        self._try_build()

    def _on_update(self, msg: MapUpdated) -> None:
        self._latest_frames = msg.frames_integrated
        if msg.frames_integrated:  # before the first frame there are no clouds to pair with
            self._on_map(self._maps.add('updated', stamp_ns(msg.header), msg, now_ns=time.monotonic_ns()))

    def _on_map(self, results: list[Matched | Dropped]) -> None:
        for result in results:
            if isinstance(result, Dropped):
                self.get_logger().warning(f'A map update is incomplete and left out: {result.reason}')
                continue
            self.update = result.parts['updated']
            self.clouds.update({name: result.parts[name] for name in MAP_CLOUDS})
        self._try_build()

    def _on_pose(self, msg: PoseStamped) -> None:
        p = msg.pose.position
        if np.all(np.isfinite([p.x, p.y, p.z])):
            self.trajectory.append(np.array([p.x, p.y, p.z]))

    def _on_request(self, msg: DecisionRequest) -> None:
        if not self.queue:
            self._head_since = time.monotonic()
        self.queue.append(msg)
        self._try_build()

    def _map_ready(self, request: DecisionRequest) -> bool:
        taken = self.update.frames_integrated + self.update.frames_dropped if self.update else 0
        return self.update is not None and taken >= request.frames_required

    def _try_build(self) -> None:
        if not self.queue or self._scoring is not None or not self._map_ready(self.queue[0]):
            return
        request = self.queue[0]
        try:
            view = self._view()
            robot = pose_from_msg(request.robot_pose)
            if not (np.all(np.isfinite(robot.position)) and np.all(np.isfinite(robot.rotation))):
                raise ValueError('the robot pose has NaN or infinite values')
        except (messages.CloudError, ValueError) as exc:
            return self._publish_partial(request, f'cannot read the map or the robot pose: {exc}')
        prepared = prepare(view, robot, config=self.config, rng=self._rng)
        if not prepared.candidates or not self._client.service_is_ready():
            reason = f"the {self.p['score_service']} service is not up" if prepared.candidates else 'nothing to score'
            return self._finish(request, view, prepared, None, reason)
        call = ScoreViewpoints.Request(candidate_poses=[pose_msg(c) for c in prepared.candidates],
                                       frames_required=request.frames_required)
        future = self._client.call_async(call)
        self._scoring = (future, request, view, prepared, time.monotonic())
        future.add_done_callback(lambda f, token=self._scoring: self._on_scores(token))

    def _on_scores(self, token) -> None:
        if self._scoring is not token:
            return  # a timed-out or replaced call
        future, request, view, prepared, called = token
        self._scoring = None
        waited = time.monotonic() - called
        answer = future.result()
        if answer is None or not answer.success:
            return self._finish(request, view, prepared, None, answer.message if answer else 'no answer', waited)
        try:
            scored = messages.scores_from_answer(answer, len(prepared.candidates))
        except ValueError as exc:
            return self._finish(request, view, prepared, None, str(exc), waited)
        self._finish(request, view, prepared, scored, None, waited)

    def _check_timeouts(self) -> None:
        if self._maps.pending:
            self._on_map(self._maps.expire(now_ns=time.monotonic_ns()))
        now = time.monotonic()
        if self._scoring is not None and now - self._scoring[-1] > self.p['scoring_timeout']:
            _, request, view, prepared, _ = self._scoring
            self._scoring = None
            self._finish(request, view, prepared, None, f"no answer within {self.p['scoring_timeout']:.0f} s")
        elif self.queue and self._scoring is None and now - self._head_since > self.p['map_timeout']:
            request = self.queue[0]
            frames = self._latest_frames
            self._publish_partial(request, f'the map holds {frames} frames, not the {request.frames_required} '
                                           f"asked for, after {self.p['map_timeout']:.0f} s")

    def _view(self):
        return messages.view_from_clouds(self.clouds, resolution=self.p['resolution'])

    def _finish(self, request: DecisionRequest, view, prepared: Prepared, scored, failure: str | None,
                scoring_time: float = 0.0) -> None:
        if failure and prepared.candidates:
            self.get_logger().error(f'Step {request.step_id}: scoring failed ({failure}); the graph has no candidates')
        scores, roi_sets = scored if scored else (None, None)
        trajectory = np.array(self.trajectory).reshape(-1, 3)
        topology = finish(prepared, view, scores, roi_sets, trajectory=trajectory, config=self.config,
                          failure=failure or '')
        header = Header(stamp=self.get_clock().now().to_msg(), frame_id=self.p['map_frame'])
        try:
            gaussians = messages.gaussian_columns(self.clouds.get('gaussians'))
        except messages.CloudError as exc:
            self.get_logger().error(f'The Gaussians cloud is unusable for the BEV ({exc}); it is left out')
            gaussians = messages.gaussian_columns(None)
        bev = messages.graph_bev(view, gaussians, trajectory, size=self.p['bev_size'])
        self._publish(request, topology, header, bev, scoring_time)

    def _publish_partial(self, request: DecisionRequest, reason: str) -> None:
        """An empty graph marked partial, and markers that clear the last one."""
        self._answered()
        self.get_logger().error(f'Step {request.step_id}: {reason}; publishing an empty graph')
        header = Header(stamp=self.get_clock().now().to_msg(), frame_id=self.p['map_frame'])
        self._graph_pub.publish(TopoGraph(header=header, episode_id=request.episode_id, step_id=request.step_id,
                                          graph_kind=self.p['graph_kind'], partial=True, status=reason))
        self._marker_pub.publish(MarkerArray(markers=[messages.Marker(header=header, ns='graph', id=0,
                                                                      action=messages.Marker.DELETEALL)]))
        self._try_build()  # the next request may be ready already

    def _answered(self) -> None:
        self.queue.popleft()
        self._head_since = time.monotonic()

    def _publish(self, request: DecisionRequest, topology, header: Header, bev, scoring_time: float) -> None:
        self._answered()
        self._graph_pub.publish(messages.graph_msg(topology, header=header, episode_id=request.episode_id,
                                                   step_id=request.step_id, kind=self.p['graph_kind'],
                                                   scoring_time=scoring_time))
        if bev is not None:
            self._bev_pub.publish(messages.bev_msg(bev, header=header, step_id=request.step_id))
        self._marker_pub.publish(messages.markers(topology, header=header))
        text = (f'Step {request.step_id}: {len(topology.positions)} nodes, {len(topology.edges)} edges, '
                f'{len(topology.candidate_nodes)} candidates in {topology.graph_seconds + topology.candidate_seconds:.2f} s')
        # rclpy refuses one call site logging at two severities: one call per severity.
        if topology.partial:
            self.get_logger().warning(f'{text} (partial: {topology.status})')
        else:
            self.get_logger().info(text)
        self._try_build()  # the next request may be ready already


def main(args: list[str] | None = None) -> int:
    return node_runtime.run_node(args, executable='skeleton', summary=__doc__.strip(), params=PARAMS, factory=SkeletonNode)


if __name__ == '__main__':
    sys.exit(main())
