"""Scripted tour: sends the bridge a path through every room of a built-in scene and waits for the outcome.

The scene and seed are the bridge's, from its first episode status, so that the two cannot disagree. With a
``map_directory`` it then waits until the mapping node has taken every frame the
bridge sent (by frame count, from map_updated) and has it save the map there. Exits 0
when the path was reached (and the map saved), 1 otherwise.
"""

from __future__ import annotations

import sys

from asr_msgs.msg import DecisionRequest, EpisodeStatus, TopoGraph
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from rclpy.node import Node
from std_msgs.msg import Header

from asr_common import node_runtime
from asr_common.errors import SceneError
from asr_common.map_saver import MapSaver
from asr_common.node_params import Param, declare
from asr_common.ros_convert import pose_msg
from asr_sim_bridge.sim.builtin_scenes import BUILTIN_SCENES, builtin_scene
from asr_sim_bridge.sim.tour import scripted_tour

PARAMS = {
    'map_frame': Param('map', 'frame of the path'),
    'path_topic': Param('plan', 'where the bridge takes paths'),
    'status_topic': Param('episode_status', 'where the bridge reports the episode'),
    'wait_for_subscribers': Param(1, 'send the path once the path topic has this many subscribers (bridge, recorder)'),
    'map_directory': Param('', 'when set: wait for the mapping node to take every frame, then save the map here'),
    'map_updated_topic': Param('map_updated', 'where the mapping node reports its frame count'),
    'save_service': Param('save_map', "the mapping node's map-saving service"),
    'request_every': Param(0, 'ask for a skeleton graph every N frames and at the end (0: never)'),
    'pose_topic': Param('camera_pose', "the bridge's camera poses, one per frame"),
    'request_topic': Param('decision_request', 'where the skeleton node takes requests'),
    'graph_topic': Param('graph', 'where the skeleton node answers'),
}


class ScriptedTour(Node):
    """Publishes one tour path once the bridge is up, then reports how it ended."""

    def __init__(self) -> None:
        super().__init__('scripted_tour')
        self.p = p = declare(self, PARAMS)
        self._poses: list | None = None  # planned on the bridge's first status, which names the scene
        latched = node_runtime.reliable_latched(1)
        self._path_pub = self.create_publisher(Path, p['path_topic'], latched)
        status_qos = node_runtime.reliable_latched(100)
        self.create_subscription(EpisodeStatus, p['status_topic'], self._on_status, status_qos)
        self._sent = False
        self._bridge_up = False
        self._episode_id = ''
        self._frames_sent: int | None = None  # known once the tour has ended
        self._reached = False
        self._saved = not p['map_directory']
        self.result: int | None = None
        self._poses_seen = 0
        self._last_pose = None
        self._asked: set[int] = set()
        self._answered: set[int] = set()
        if p['request_every'] > 0:
            self.create_subscription(PoseStamped, p['pose_topic'], self._on_pose, status_qos)
            self.create_subscription(TopoGraph, p['graph_topic'], self._on_graph, status_qos)
            self._request_pub = self.create_publisher(DecisionRequest, p['request_topic'], status_qos)
        if p['map_directory']:
            self._saver = MapSaver(self, directory=p['map_directory'], updated_topic=p['map_updated_topic'],
                                   service=p['save_service'], on_done=self._on_saved)
        # Sending waits for both the bridge's first status and enough subscribers, which
        # can come in either order: a timer looks, not only the status callback.
        self._timer = self.create_timer(0.1, self._send_when_ready)

    def _send_when_ready(self) -> None:
        if not self._sent and self._bridge_up and \
                self._path_pub.get_subscription_count() >= self.p['wait_for_subscribers']:
            self._send()

    def _plan(self, status: EpisodeStatus) -> None:
        """The tour of the scene the bridge names; a scene that is not built in ends the node (exit code 2)."""
        if status.scene not in BUILTIN_SCENES:
            raise SceneError(f"The scripted tour walks built-in scenes only; the bridge simulates '{status.scene}'.")
        scene = builtin_scene(status.scene, status.seed)
        self._poses = scripted_tour(scene)
        self.get_logger().info(f"Tour of '{scene.name}' seed {status.seed}: {len(self._poses)} waypoints")

    def _on_status(self, status: EpisodeStatus) -> None:
        if self._poses is None:
            self._plan(status)
        self._bridge_up = True
        self._episode_id = status.episode_id  # the skeleton answers requests of the bridge's episode
        if not self._sent:
            self._send_when_ready()
            return
        if status.motions >= 1 and status.motion == EpisodeStatus.MOTION_IDLE and \
                status.last_outcome != EpisodeStatus.OUTCOME_NONE:
            if self._frames_sent is not None:
                return
            self._reached = reached = status.last_outcome == EpisodeStatus.OUTCOME_REACHED
            text = f'Tour ended: {status.message}; {status.frames_used} frames, {status.path_length:.2f} m'
            if reached:  # one call per severity: rclpy refuses one call site logging at two
                self.get_logger().info(text)
            else:
                self.get_logger().error(text)
            self._frames_sent = status.frames_used
            self._ask_at_end()
            if self.p['map_directory']:
                self._saver.save_after(status.frames_used)
            self._finish_when_done()

    def _on_pose(self, msg: PoseStamped) -> None:
        self._poses_seen += 1
        self._last_pose = msg.pose
        if self._poses_seen % self.p['request_every'] == 0:
            self._ask(self._poses_seen)
        self._ask_at_end()

    def _ask_at_end(self) -> None:
        """The last request once the tour has ended and its last pose is in (they may come in either order)."""
        frames = self._frames_sent
        if self.p['request_every'] > 0 and frames is not None and self._poses_seen >= frames and \
                frames not in self._asked:
            self._ask(frames)

    def _ask(self, frames: int) -> None:
        if frames in self._asked:
            return
        self._asked.add(frames)
        self._request_pub.publish(DecisionRequest(
            header=Header(stamp=self.get_clock().now().to_msg(), frame_id=self.p['map_frame']),
            episode_id=self._episode_id,
            step_id=frames, frames_required=frames, robot_pose=self._last_pose))

    def _on_graph(self, graph: TopoGraph) -> None:
        self._answered.add(graph.step_id)
        self.get_logger().info(f'Graph for frame {graph.step_id}: {len(graph.node_positions)} nodes, '
                               f'{len(graph.candidate_nodes)} candidates' + (f' (partial: {graph.status})'
                                                                             if graph.partial else ''))
        self._finish_when_done()

    def _finish_when_done(self) -> None:
        if self.result is not None or self._frames_sent is None or not self._saved:
            return
        if self.p['request_every'] > 0 and (self._frames_sent not in self._asked or not self._asked <= self._answered):
            return
        self.result = 0 if self._reached else 1

    def _on_saved(self, files: list[str] | None) -> None:
        if files is None:
            self.result = 1
            return
        self._saved = True
        self._finish_when_done()

    def finished(self) -> bool:
        return self.result is not None

    def exit_code(self) -> int:
        return self.result if self.result is not None else 0

    def _send(self) -> None:
        header = Header(stamp=self.get_clock().now().to_msg(), frame_id=self.p['map_frame'])
        path = Path(header=header, poses=[PoseStamped(header=header, pose=pose_msg(p)) for p in self._poses])
        self._path_pub.publish(path)
        self._sent = True
        self._timer.cancel()
        self.get_logger().info('Tour path sent')


def main(args: list[str] | None = None) -> int:
    return node_runtime.run_node(args, executable='scripted_tour', summary=__doc__.strip(), params=PARAMS,
                                 factory=ScriptedTour)


if __name__ == '__main__':
    sys.exit(main())
