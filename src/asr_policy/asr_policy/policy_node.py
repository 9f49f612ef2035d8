"""Policy node: the decision half of the closed loop, synchronised by step ids and frame counts.

Once the bridge reports its episode and a camera pose has come, it asks the skeleton
node for a graph (decision_request with the frames the map must hold); on that graph
it picks a candidate, plans the path along the graph and publishes it (plan) with the
goal (goal, for a base that plans its own path and for the record: the bridge would
take goal_pose as a second motion); when the bridge reports the motion over it asks
again. A path blocked at its first step, or one into a goal the bridge refused, is
avoided from then on until the robot moves. A decision's record (decision_record:
choice, scores, eq. (1) reward terms, timing) is published once the next graph shows
whether the step completed the reconstruction. The episode ends when no reachable
candidate still sees unexplored space (complete: terminal, with the bonus), when the
graph offers nothing (partial), when the frame budget is spent, or after max_stalled
motions in a row that took no frame. With map_directory set, the mapping node then
saves the map there. Then episode_result says the episode is over (why, frames, the map's
files). The node exits 0, or 1 when the map could not be saved; with exit_when_done false
it stays, and a status naming a new episode (the bridge's reset_episode) starts a fresh
loop, as a new node would, with the parameters' values at that moment (`ros2 param set`
between episodes: another seed, policy or model file) and the map saved in
map_directory/<episode id>.

With policy learned the model file (checkpoint) is read when the node starts: a missing,
damaged or mismatched file (or one trained on another graph kind than the node's
graph_kind, which must match the skeleton's) is one FATAL line and exit code 2 before
anything is asked; a graph of another kind than the model's stops the node the same way.
"""

from __future__ import annotations

import os
import sys
import time

from asr_msgs.msg import BevImage, DecisionRecord, DecisionRequest, EpisodeResult, EpisodeStatus, TopoGraph
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from rclpy.node import Node
from std_msgs.msg import Header

from asr_common import node_runtime
from asr_common.episodes import EpisodeWatch, Recent
from asr_common.errors import AsrError
from asr_common.logs import LogLine
from asr_common.map_saver import MapSaver
from asr_common.node_params import current, declare
from asr_common.ros_convert import stamp_ns
from asr_common.sync import Dropped, Matched, StampSync
from asr_common.threads import limit_threads, resolve
from asr_policy import decision
from asr_policy.loop import Action, Ask, End, Move, PolicyLoop, Record, camera_pose_problem
from asr_policy.params import PARAMS, loop_config

# Camera poses kept for a new episode whose first frames came before its status.
REPLAYED_POSES = 32


class PolicyNode(Node):
    """Pairs graphs with their BEVs and publishes what the loop decides; the loop lives in asr_policy.loop."""

    def __init__(self) -> None:
        super().__init__('policy')
        self.p = p = declare(self, PARAMS)
        limit_threads(resolve(p['threads']))
        self.loop = PolicyLoop(loop_config(p), header=self._header)
        self._episodes, self._poses = EpisodeWatch(), Recent[PoseStamped](REPLAYED_POSES)
        deep = node_runtime.reliable_latched(100)
        self.create_subscription(EpisodeStatus, p['status_topic'], self._on_status, deep)
        self.create_subscription(PoseStamped, p['pose_topic'], self._on_pose, deep)
        self.create_subscription(TopoGraph, p['graph_topic'], self._on_graph, deep)
        self.create_subscription(BevImage, p['bev_topic'], self._on_bev, deep)
        # A graph and its BEV are two topics, so either may come first: they pair by step id.
        self._views = StampSync(pivot='graph', tolerances={'bev': 0}, hold_ns=int(p['bev_timeout'] * 1e9),
                                labels={'bev': 'BEV'})
        self.create_timer(0.1, lambda: self._on_views(self._views.expire(now_ns=time.monotonic_ns())))
        self.create_timer(1.0, lambda: self._act(self.loop.on_tick()))  # asks again for a graph that never came
        self._request_pub = self.create_publisher(DecisionRequest, p['request_topic'], deep)
        self._goal_pub = self.create_publisher(PoseStamped, p['goal_topic'], deep)
        self._plan_pub = self.create_publisher(Path, p['plan_topic'], deep)
        self._record_pub = self.create_publisher(DecisionRecord, p['record_topic'], deep)
        self._result_pub = self.create_publisher(EpisodeResult, p['result_topic'], deep)
        self._ended: End | None = None  # the episode's end, until its result is published
        self.result: int | None = None
        self._saver = MapSaver(self, directory=p['map_directory'], updated_topic=p['updated_topic'],
                               service=p['save_service'], on_done=self._on_saved) if p['map_directory'] else None
        policy = self.loop.policy
        about = f' ({policy.describe()})' if hasattr(policy, 'describe') else ''
        self.get_logger().info(f"Policy '{policy.name}'{about} waits for the bridge")

    def finished(self) -> bool:
        return self.result is not None and self.p['exit_when_done']

    def exit_code(self) -> int:
        return self.result or 0

    def on_stop(self, _executor) -> None:
        node_runtime.flush([self._record_pub, self._goal_pub, self._plan_pub, self._request_pub, self._result_pub])

    def _on_status(self, msg: EpisodeStatus) -> None:
        start, refused = self._episodes.take(msg)
        if refused:
            return node_runtime.write_log(self, refused)
        if start is not None and start.follows:  # after another episode: a fresh loop, as a new node has
            self.get_logger().info(f"Episode '{start.episode_id}' begins: deciding afresh")
            self.loop, self.result = self._fresh_loop(), None
            for pose in self._poses.since(start.stamp_ns):
                self._act(self.loop.on_pose(pose))
        self._act(self.loop.on_status(msg))

    def _fresh_loop(self) -> PolicyLoop:
        """A loop with the parameters' current values; the last good ones when those are refused."""
        wanted = current(self, PARAMS)
        try:
            loop = PolicyLoop(loop_config(wanted), header=self._header)
        except AsrError as exc:
            self.get_logger().error(f'The new parameters are refused ({exc}); the episode keeps the last ones')
            return PolicyLoop(loop_config(self.p), header=self._header)
        self.p = wanted
        return loop

    def _on_pose(self, msg: PoseStamped) -> None:
        problem = camera_pose_problem(msg)
        if problem:  # not kept for a later episode either, nor its stamp noted
            return self.get_logger().error(f'Dropped a camera pose: {problem}')
        if self._episodes.is_over(stamp_ns(msg.header)):
            return  # a late pose of an episode that is over
        self._episodes.note(stamp_ns(msg.header))
        self._poses.add(stamp_ns(msg.header), msg)
        self._act(self.loop.on_pose(msg))

    def _on_graph(self, graph: TopoGraph) -> None:
        if graph.partial:  # a partial graph comes without a BEV
            return self._decide(graph, None)
        self._on_views(self._views.add('graph', graph.step_id, graph, now_ns=time.monotonic_ns()))

    def _on_bev(self, bev: BevImage) -> None:
        self._on_views(self._views.add('bev', bev.step_id, bev, now_ns=time.monotonic_ns()))

    def _on_views(self, views: list[Matched | Dropped]) -> None:
        for view in views:
            if isinstance(view, Dropped):
                self.get_logger().warning(f'Step {view.stamp_ns}: {view.reason}; deciding on the graph alone')
            self._decide(view.parts['graph'], view.parts.get('bev'))

    def _decide(self, graph: TopoGraph, bev: BevImage | None) -> None:
        try:
            array = decision.bev_array(bev) if bev is not None else None
        except ValueError as exc:
            self.get_logger().error(f'Step {graph.step_id}: the BEV is unusable ({exc}); deciding on the graph alone')
            array = None
        self._act(self.loop.on_graph(graph, array))

    def _act(self, actions: list[Action]) -> None:
        for action in actions:
            if isinstance(action, Ask):
                self._request_pub.publish(action.request)
            elif isinstance(action, Move):
                self._plan_pub.publish(action.plan)
                self._goal_pub.publish(action.goal)
            elif isinstance(action, Record):
                self._record_pub.publish(action.record)
            elif isinstance(action, End):
                self._end(action)
            elif isinstance(action, LogLine):
                node_runtime.write_log(self, [action])

    def _end(self, end: End) -> None:
        self._ended = end
        if self._saver is None:
            self._on_saved(None)
        elif self.p['exit_when_done']:
            self._saver.save_after(end.frames_used, episode_id=self._episodes.episode_id)
        else:
            episode = self._episodes.episode_id
            self._saver.save_after(end.frames_used, episode_id=episode,
                                   directory=os.path.join(self.p['map_directory'], episode))

    def _on_saved(self, files: list[str] | None) -> None:
        self.result = 0 if files is not None or self._saver is None else 1
        end, self._ended = self._ended, None
        if end is not None:
            self._result_pub.publish(EpisodeResult(
                header=self._header(), episode_id=self._episodes.episode_id, ending=end.why, terminal=end.terminal,
                frames_used=end.frames_used, steps=self.loop.step, map_saved=files is not None,
                map_files=files or []))

    def _header(self) -> Header:
        return Header(stamp=self.get_clock().now().to_msg(), frame_id=self.p['map_frame'])


def main(args: list[str] | None = None) -> int:
    return node_runtime.run_node(args, executable='policy', summary=__doc__.strip(), params=PARAMS, factory=PolicyNode)


if __name__ == '__main__':
    sys.exit(main())
