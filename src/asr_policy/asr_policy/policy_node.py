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
saves the map there. The node exits 0, or 1 when the map could not be saved.
"""

from __future__ import annotations

import sys
import time

import numpy as np
from asr_msgs.msg import BevImage, DecisionRecord, DecisionRequest, EpisodeStatus, TopoGraph
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from rclpy.node import Node
from std_msgs.msg import Header

from asr_common.sync import Dropped, Matched, StampSync
from asr_common.threads import limit_threads, resolve
from asr_policy import decision
from asr_policy.policies import make_policy
from asr_sim_bridge import node_runtime
from asr_sim_bridge.map_saver import MapSaver
from asr_sim_bridge.node_params import Param, declare
from asr_sim_bridge.ros_convert import pose_from_msg

PARAMS = {
    'policy': Param('activegs', 'activegs, nearest_frontier or random'),
    'seed': Param(0, "seed of the policy's random choices"),
    'epsilon': Param(0.0, 'exploration noise: the share of decisions that take a random reachable candidate'),
    'map_directory': Param('', 'when set, have the mapping node save the map there once the episode is over'),
    'save_service': Param('save_map', ''), 'updated_topic': Param('map_updated', ''),
    'max_stalled': Param(5, 'end the episode after this many motions in a row that took no frame (rejected or blocked)'),
    'completion_share': Param(0.01, 'a candidate is a viewpoint while this share of its rays ends in unknown space; '
                              'none reachable: the reconstruction is complete'),
    'step': Param(0.3, "metres per robot step (the bridge's): how much of a path blocked at once is avoided"),
    'map_frame': Param('map', ''),
    'status_topic': Param('episode_status', ''), 'pose_topic': Param('camera_pose', ''),
    'graph_topic': Param('graph', ''), 'bev_topic': Param('bev', "the skeleton's BEV, paired with the graph by step id"),
    'bev_timeout': Param(5.0, 'seconds a complete graph waits for its BEV (either may arrive first) before the policy '
                         'decides on the graph alone'),
    'threads': Param(1, 'torch, OpenMP and BLAS threads (the node idles while the others map and score)'),
    'request_topic': Param('decision_request', ''),
    'plan_topic': Param('plan', 'the path along the graph, ending on the goal: what the bridge follows'),
    'goal_topic': Param('goal', "the chosen camera pose alone (remap to goal_pose for a base that plans its own path)"),
    'record_topic': Param('decision_record', ''),
}


class PolicyNode(Node):
    """Holds the loop's state; choosing and planning live in the core modules."""

    def __init__(self) -> None:
        super().__init__('policy')
        self.p = p = declare(self, PARAMS)
        limit_threads(resolve(p['threads']))
        self.policy = make_policy(p['policy'], epsilon=p['epsilon'])
        self._rng = np.random.default_rng(p['seed'])
        deep = node_runtime.reliable_latched(100)
        self.create_subscription(EpisodeStatus, p['status_topic'], self._on_status, deep)
        self.create_subscription(PoseStamped, p['pose_topic'], self._on_pose, deep)
        self.create_subscription(TopoGraph, p['graph_topic'], self._on_graph, deep)
        self.create_subscription(BevImage, p['bev_topic'], self._on_bev, deep)
        # A graph and its BEV are two topics, so either may come first: they pair by step id.
        self._views = StampSync(pivot='graph', tolerances={'bev': 0}, hold_ns=int(p['bev_timeout'] * 1e9),
                                labels={'bev': 'BEV'})
        self.create_timer(0.1, lambda: self._on_views(self._views.expire(now_ns=time.monotonic_ns())))
        self._request_pub = self.create_publisher(DecisionRequest, p['request_topic'], deep)
        self._goal_pub = self.create_publisher(PoseStamped, p['goal_topic'], deep)
        self._plan_pub = self.create_publisher(Path, p['plan_topic'], deep)
        self._record_pub = self.create_publisher(DecisionRecord, p['record_topic'], deep)
        self.status: EpisodeStatus | None = None
        self.pose = None
        self.step = 0
        self.motions_sent = 0
        self.waiting = 'start'  # start -> graph -> motion -> graph ... -> done
        self._open_record: DecisionRecord | None = None
        self._requested_at = 0.0
        self._path_at_goal = 0.0
        self._frames_at_goal = 0
        self._poses_seen = 0
        self._stalled = 0
        self._blocked: list = []
        self._decision: decision.Decision | None = None
        self._start = None
        self.result: int | None = None
        self._saver = MapSaver(self, directory=p['map_directory'], updated_topic=p['updated_topic'],
                               service=p['save_service'], on_done=self._on_saved) if p['map_directory'] else None
        self.get_logger().info(f"Policy '{self.policy.name}' waits for the bridge")

    def finished(self) -> bool:
        return self.result is not None

    def exit_code(self) -> int:
        return self.result or 0

    def on_stop(self, _executor) -> None:
        node_runtime.flush([self._record_pub, self._goal_pub, self._plan_pub, self._request_pub], timeout_s=30.0)

    def _on_pose(self, msg: PoseStamped) -> None:
        self.pose = msg.pose
        self._poses_seen += 1
        self._advance()

    def _on_status(self, msg: EpisodeStatus) -> None:
        self.status = msg
        self._advance()

    def _advance(self) -> None:
        if self.status is None or self.pose is None or self.result is not None:
            return
        if self._poses_seen < self.status.frames_used:
            return  # the pose of the latest frame is still on its way: the request must carry it
        status = self.status
        if self.waiting == 'start':
            self._request()
        elif self.waiting == 'motion' and status.motions >= self.motions_sent and status.motion == EpisodeStatus.MOTION_IDLE \
                and status.last_outcome != EpisodeStatus.OUTCOME_NONE and status.frames_used >= self._frames_at_goal:
            if status.last_outcome != EpisodeStatus.OUTCOME_REACHED:
                self.get_logger().warning(f'Step {self.step}: the goal ended {status.message}')
            verdict = decision.after_motion(status, self._decision, start=self._start, frames_at_goal=self._frames_at_goal,
                                            stalled=self._stalled, blocked=self._blocked,
                                            max_stalled=self.p['max_stalled'], step=self.p['step'])
            self._stalled, self._blocked = verdict.stalled, verdict.blocked
            if verdict.ending:
                self._end(terminal=False, why=verdict.ending)
            else:
                self._request()

    def _request(self) -> None:
        self.step += 1
        self.waiting = 'graph'
        self._requested_at = time.perf_counter()
        self._request_pub.publish(DecisionRequest(
            header=self._header(), episode_id=self.status.episode_id, step_id=self.step,
            frames_required=self.status.frames_used, robot_pose=self.pose))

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
        if self.waiting != 'graph' or graph.step_id != self.step:
            return
        started = time.perf_counter()
        try:
            view = decision.bev_array(bev) if bev is not None else None
        except ValueError as exc:
            self.get_logger().error(f'Step {self.step}: the BEV is unusable ({exc}); deciding on the graph alone')
            view = None
        chosen = decision.decide(graph, self.pose, policy=self.policy, rng=self._rng, blocked=self._blocked,
                                 completion_share=self.p['completion_share'], bev=view)
        if chosen.ending:
            self._close_record(complete=chosen.terminal)
            return self._end(terminal=chosen.terminal, why=chosen.ending)
        self._close_record(complete=False)
        header = self._header()
        plan, goal = decision.motion_messages(chosen, header)
        self._plan_pub.publish(plan)
        self._goal_pub.publish(goal)
        self._decision, self._start = chosen, pose_from_msg(self.pose).position
        self.motions_sent = self.status.motions + 1
        self._frames_at_goal = self.status.frames_used
        self._path_at_goal = self.status.path_length
        now = time.perf_counter()
        self._open_record = decision.open_record(
            chosen, graph, header=header, episode_id=self.status.episode_id, step_id=self.step, policy=self.policy.name,
            decision_time=now - self._requested_at, selection_time=now - started)
        self.waiting = 'motion'
        self.get_logger().info(f'Step {self.step}: candidate {chosen.choice.candidate} of '
                               f'{len(chosen.observation.candidate_nodes)}, {chosen.choice.path_length:.2f} m along the graph')

    def _close_record(self, *, complete: bool) -> None:
        """The previous decision's record, now that its next state is known."""
        if self._open_record is None:
            return
        self._record_pub.publish(decision.close_record(
            self._open_record, travel_cost=self.status.path_length - self._path_at_goal, complete=complete))
        self._open_record = None

    def _end(self, *, terminal: bool, why: str) -> None:
        self._close_record(complete=terminal)
        self.waiting = 'done'
        self.get_logger().info(f'Episode over after {self.step} steps: {why}')
        if self._saver is None:
            self.result = 0
        else:
            self._saver.save_after(self.status.frames_used)

    def _on_saved(self, saved: bool) -> None:
        self.result = 0 if saved else 1

    def _header(self) -> Header:
        return Header(stamp=self.get_clock().now().to_msg(), frame_id=self.p['map_frame'])


def main(args: list[str] | None = None) -> int:
    return node_runtime.run_node(args, executable='policy', summary=__doc__.strip(), params=PARAMS, factory=PolicyNode)


if __name__ == '__main__':
    sys.exit(main())
