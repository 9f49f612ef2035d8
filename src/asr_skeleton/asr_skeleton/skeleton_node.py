"""Skeleton node: on each decision request, the graph of free space with scored candidate viewpoints.

Keeps the mapping node's latest complete map (map_updated and its clouds, paired by
stamp) and the camera trajectory; a status that names a new episode (episode_status)
starts a new trajectory, with the parameters' values at that moment (another seed, set
between episodes), and the requests of other episodes still queued are dropped.
A decision request waits until the map of its episode holds the frames it asks for
and the trajectory their camera poses (callbacks run in the executor's order, not in
the order messages came: a node that starts late gets the latched map before the
poses); then the node extracts the skeleton graph, samples candidates, has the mapping node
score them (score_viewpoints), clusters and links them, and publishes the graph
(asr_msgs/TopoGraph), the BEV image and a MarkerArray. A map that never comes, a
scoring service that is down or slow, an empty map or a robot outside free space give
a graph marked partial with the reason, never a hang.
"""

from __future__ import annotations

import sys
import time
from collections import deque

from asr_msgs.msg import BevImage, DecisionRequest, EpisodeStatus, MapUpdated, TopoGraph
from asr_msgs.srv import ScoreViewpoints
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header
from visualization_msgs.msg import MarkerArray

from asr_common import logs, names, node_runtime
from asr_common.errors import AsrError
from asr_common.node_params import current, declare
from asr_common.threads import limit_threads, resolve
from asr_skeleton.graph_core import Begun, GraphOutput, SkeletonCore
from asr_skeleton.params import PARAMS, SkeletonConfig, skeleton_config


class SkeletonNode(Node):
    """Holds the requests in order and the scoring call in flight; the work lives in graph_core."""

    def __init__(self) -> None:
        super().__init__('skeleton')
        self.p = p = declare(self, PARAMS)
        limit_threads(resolve(p['threads']))
        self.core = SkeletonCore(skeleton_config(p))
        self.queue: deque[DecisionRequest] = deque()  # answered in order; the head waits for its map
        self._head_since = 0.0
        self._scoring: tuple | None = None  # (future, begun, called at)
        latched = node_runtime.reliable_latched(1)
        deep = node_runtime.reliable_latched(100)
        for name in names.CLOUDS:
            self.create_subscription(PointCloud2, p[f'{name}_topic'], lambda m, n=name: self._on_cloud(n, m), latched)
        self.create_subscription(MapUpdated, p['updated_topic'], self._on_update, latched)
        self.create_subscription(PoseStamped, p['pose_topic'], self._on_pose, deep)
        self.create_subscription(DecisionRequest, p['request_topic'], self._on_request, deep)
        self.create_subscription(EpisodeStatus, p['status_topic'], self._on_status, deep)
        self._client = self.create_client(ScoreViewpoints, p['score_service'])
        # One graph and BEV per decision, an event stream: with a history of one, a graph published
        # before a slower reader (the recorder) acknowledged the previous one replaced it there.
        self._graph_pub = self.create_publisher(TopoGraph, p['graph_topic'], deep)
        self._bev_pub = self.create_publisher(BevImage, p['bev_topic'], deep)
        self._marker_pub = self.create_publisher(MarkerArray, p['markers_topic'], latched)
        self.create_timer(0.5, self._check_timeouts)
        reach = self.core.config.topology.reach
        ground = f' for a ground robot: {reach.describe()}' if p['profile'] == 'ground' else ''
        self.get_logger().info(f"Skeleton graphs ({p['graph_kind']}, {p['profile']}) at {p['resolution']} m voxels"
                               f'{ground}')

    def on_stop(self, _executor) -> None:
        """The last graph, BEV and markers still in flight to a slower subscriber are delivered before exit."""
        if not node_runtime.flush([self._graph_pub, self._bev_pub, self._marker_pub]):
            self.get_logger().warning('Not every subscriber acknowledged the last graph before shutdown')

    def _on_cloud(self, name: str, msg: PointCloud2) -> None:
        node_runtime.write_log(self, self.core.add_cloud(name, msg, now_ns=time.monotonic_ns()))
        self._try_build()

    def _on_update(self, msg: MapUpdated) -> None:
        node_runtime.write_log(self, self.core.add_update(msg, now_ns=time.monotonic_ns()))
        self._try_build()

    def _on_pose(self, msg: PoseStamped) -> None:
        node_runtime.write_log(self, self.core.add_pose(msg))
        self._try_build()

    def _on_status(self, msg: EpisodeStatus) -> None:
        before = self.core.episodes.episode_id
        log = self.core.on_status(msg, next_config=self._next_config)
        episode = self.core.episodes.episode_id
        stale = [r for r in self.queue if r.episode_id != episode] if episode != before else []
        if stale:
            if self._scoring is not None and self._scoring[1].request.episode_id != episode:
                self._scoring = None  # its answer, for the old map, is ignored when it comes
            self.queue = deque(r for r in self.queue if r.episode_id == episode)
            self._head_since = time.monotonic()
            log.append(logs.info(f'Dropped {len(stale)} requests of the episode before'))
        node_runtime.write_log(self, log)
        self._try_build()

    def _next_config(self) -> SkeletonConfig:
        """The parameters' current values for a new episode; the last good ones when those are refused."""
        try:
            return skeleton_config(current(self, PARAMS))
        except AsrError as exc:
            self.get_logger().error(f'The new parameters are refused ({exc}); the episode keeps the last ones')
            return self.core.config

    def _on_request(self, msg: DecisionRequest) -> None:
        if not self.queue:
            self._head_since = time.monotonic()
        self.queue.append(msg)
        self._try_build()

    def _try_build(self) -> None:
        if not self.queue or self._scoring is not None or not self.core.map_ready(self.queue[0]):
            return
        begun = self.core.begin(self.queue[0], header=self._header())
        if isinstance(begun, GraphOutput):
            return self._publish(begun)
        if begun.scoring is None or not self._client.service_is_ready():
            down = '' if begun.scoring is None else f"the {self.p['score_service']} service is not up"
            return self._finish(begun, None, failure=down)
        future = self._client.call_async(begun.scoring)
        self._scoring = (future, begun, time.monotonic())
        future.add_done_callback(lambda f, token=self._scoring: self._on_scores(token))

    def _on_scores(self, token) -> None:
        if self._scoring is not token:
            return  # a timed-out or replaced call
        future, begun, called = token
        self._scoring = None
        self._finish(begun, future.result(), failure='no answer', scoring_time=time.monotonic() - called)

    def _check_timeouts(self) -> None:
        if self.core.waiting:
            node_runtime.write_log(self, self.core.expire(now_ns=time.monotonic_ns()))
            self._try_build()
        now = time.monotonic()
        if self._scoring is not None and now - self._scoring[-1] > self.p['scoring_timeout']:
            _, begun, _ = self._scoring
            self._scoring = None
            self._finish(begun, None, failure=f"no answer within {self.p['scoring_timeout']:.0f} s")
        elif self.queue and self._scoring is None and now - self._head_since > self.p['map_timeout']:
            request = self.queue[0]
            self._publish(self.core.partial(
                request, f"{self.core.not_ready(request)}, after {self.p['map_timeout']:.0f} s", header=self._header()))

    def _finish(self, begun: Begun, answer: ScoreViewpoints.Response | None, *, failure: str,
                scoring_time: float = 0.0) -> None:
        self._publish(self.core.finish(begun, answer, header=self._header(), failure=failure,
                                       scoring_time=scoring_time))

    def _publish(self, output: GraphOutput) -> None:
        self.queue.popleft()
        self._head_since = time.monotonic()
        node_runtime.write_log(self, output.log)  # first: whoever reacts to the graph finds the reason logged
        self._graph_pub.publish(output.graph)
        if output.bev is not None:
            self._bev_pub.publish(output.bev)
        self._marker_pub.publish(output.markers)
        self._try_build()  # the next request may be ready already

    def _header(self) -> Header:
        return Header(stamp=self.get_clock().now().to_msg(), frame_id=self.p['map_frame'])


def main(args: list[str] | None = None) -> int:
    return node_runtime.run_node(args, executable='skeleton', summary=__doc__.strip(), params=PARAMS,
                                 factory=SkeletonNode)


if __name__ == '__main__':
    sys.exit(main())
