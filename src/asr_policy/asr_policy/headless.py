"""Headless runner: one closed-loop episode in one process, without DDS, with the node graph's bag layout.

The four halves are the nodes' own cores, called through the nodes' own message
conversions (the bridge's frame messages, the mapper, the skeleton's prepare and
finish, the policy's decide), in the order the node graph runs them: frame, map
update, decision request, graph, plan, motion. With the mapping's fixed number of
optimisation steps per frame, an episode gives the same trajectory as the node
graph for the same scene, seeds and policy.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Callable, NamedTuple

import numpy as np
from asr_msgs.msg import BevImage, DecisionRecord, DecisionRequest, EpisodeStatus, MapUpdated, TopoGraph
from asr_msgs.srv import ScoreViewpoints
from std_msgs.msg import Header

from asr_mapping import map_messages
from asr_mapping.frames import FrameError, make_frame
from asr_mapping.mapper import Mapper
from asr_mapping.rasterizer import Surfels
from asr_mapping.mapping_node import PARAMS as MAPPING_PARAMS
from asr_mapping.mapping_node import mapper_config, publish_gaussians
from asr_policy import decision
from asr_policy.episode_bag import Sink
from asr_policy.policies import make_policy
from asr_policy.policy_node import PARAMS as POLICY_PARAMS
from asr_sim_bridge.frame_messages import Frames, frame_messages, status_message
from asr_sim_bridge.launch_description import package_share
from asr_sim_bridge.node_config import node_parameters
from asr_sim_bridge.ros_convert import pose_from_msg, pose_msg, stamp_at
from asr_sim_bridge.sim.episode import Motion, MotionOutcome
from asr_sim_bridge.sim.world import BridgeConfig, load_scene, make_world
from asr_sim_bridge.sim_bridge_node import PARAMS as BRIDGE_PARAMS
from asr_skeleton import messages
from asr_skeleton.skeleton_node import PARAMS as SKELETON_PARAMS
from asr_skeleton.skeleton_node import topology_config
from asr_skeleton.topology import finish, prepare

NODE_FILES = {'sim_bridge': ('asr_sim_bridge', 'sim_bridge.yaml', BRIDGE_PARAMS),
              'mapping': ('asr_mapping', 'mapping.yaml', MAPPING_PARAMS),
              'skeleton': ('asr_skeleton', 'skeleton.yaml', SKELETON_PARAMS),
              'policy': ('asr_policy', 'policy.yaml', POLICY_PARAMS)}


class Settings(NamedTuple):
    """The parameters each node of explore.yaml would run with."""

    sim_bridge: dict
    mapping: dict
    skeleton: dict
    policy: dict


def load_settings(overrides: list[str] | tuple[str, ...] = ()) -> Settings:
    """The installed YAML files of the four nodes, then ``NODE:NAME:=VALUE`` overrides (asr_launch's --param)."""
    values = {}
    for node, (package, name, params) in NODE_FILES.items():
        values[node] = node_parameters(node, params, files=[package_share(package) / 'config' / name], overrides=overrides)
    return Settings(**values)


class Timings(NamedTuple):
    """Seconds per decision step (graph extraction, candidate scoring, selection) and per mapped frame."""

    graph: list[float]
    scoring: list[float]
    selection: list[float]
    mapping: list[float]


class EpisodeSummary(NamedTuple):
    episode_id: str
    scene: str
    seed: int
    policy: str
    frames: int
    path_length: float
    steps: int
    ending: str
    terminal: bool
    trajectory: np.ndarray  # (F, 3) camera positions, one per frame
    records: list[DecisionRecord]
    timings: Timings
    wall_seconds: float
    surfels: Surfels  # the final map
    map_files: list[Path]  # saved when the policy's map_directory is set


def _topic(name: str) -> str:
    return '/' + name.lstrip('/')


class _Bridge:
    """The sim_bridge node's half: robot, camera and the messages it would publish."""

    def __init__(self, p: dict, sink: Sink) -> None:
        self.p, self.sink = p, sink
        config = BridgeConfig(p['scene'], p['seed'], p['up_axis'], p['camera_profile'], p['width'], p['height'],
                              p['depth_noise'], p['motion_profile'], p['mode'], p['step'], p['frame_budget'])
        self.scene = load_scene(config.scene, seed=config.seed, up_axis=config.up_axis)
        self.camera, self.robot = make_world(config, self.scene)
        self.motion = Motion(self.robot)
        self.frames = Frames(p['map_frame'], p['camera_frame'], p['depth_encoding'], p['publish_points'])
        self.outcome, self.motions, self.message = MotionOutcome.NONE, 0, 'episode started'

    def stamp(self):
        return stamp_at(self.robot.sim_time)

    def now_ns(self) -> int:
        stamp = self.stamp()
        return stamp.sec * 1_000_000_000 + stamp.nanosec

    def frame(self, velocity: np.ndarray) -> dict:
        out = frame_messages(self.camera.render(self.robot.pose), pose=self.robot.pose, velocity=velocity,
                             stamp=self.stamp(), model=self.camera.model, frames=self.frames)
        now = self.now_ns()
        self.sink.write('/clock', now, out['clock'])
        for name, msg in out.items():
            if name != 'clock':
                self.sink.write(_topic(self.p[f'{name}_topic']), now, msg)
        self.publish_status()
        return out

    def status(self) -> EpisodeStatus:
        return status_message(self.robot, stamp=self.stamp(), map_frame=self.p['map_frame'],
                              episode_id=self.p['episode_id'], scene=self.scene.name, seed=self.p['seed'],
                              moving=self.motion.moving, outcome=self.outcome, motions=self.motions, message=self.message)

    def publish_status(self) -> None:
        self.sink.write(_topic(self.p['status_topic']), self.now_ns(), self.status())

    def follow(self, plan, on_frame: Callable[[dict], None]) -> None:
        """Follow a Path message as the bridge does: reject it, or step and render until the motion is over."""
        self.motions += 1
        rejected = self.motion.start([pose_from_msg(s.pose) for s in plan.poses])
        if rejected:
            self.outcome, self.message = MotionOutcome.REJECTED, f'rejected path: {rejected}'
            return self.publish_status()
        self.message = f'following a path of {len(self.motion.steps)} steps'
        while (tick := self.motion.tick()) is not None:
            if not tick.taken:
                self.outcome, self.message = tick.outcome, tick.message
                return self.publish_status()
            if tick.outcome != MotionOutcome.NONE:
                self.outcome, self.message = tick.outcome, tick.message
            on_frame(self.frame(tick.velocity))


class _Mapping:
    """The mapping node's half: frames through the node's decoding into the mapper, map clouds out."""

    def __init__(self, p: dict, sink: Sink) -> None:
        self.p, self.sink = p, sink
        self.mapper = Mapper(mapper_config(p))
        self.clouds: dict[str, object] = {}
        self.seconds: list[float] = []
        self.dropped = 0
        self.stamp: int | None = None
        self.updated = MapUpdated(header=map_messages.map_header(None, p['map_frame']))

    def integrate(self, out: dict) -> None:
        info, pose = out['colour_info'], out['pose']
        rotation, position = map_messages.camera_pose(pose.pose)
        stamp = map_messages.stamp_ns(pose.header)
        try:
            frame = make_frame(stamp_ns=stamp, colour=map_messages.image_fields(out['colour']),
                               depth=map_messages.image_fields(out['depth']), k=tuple(info.k),
                               info_size=(info.width, info.height), rotation=rotation, position=position)
        except FrameError:
            self.dropped += 1  # as the node: the frame is counted, the map and its clouds stay as they were
            self.updated.frames_dropped = self.dropped
            return self.sink.write(_topic(self.p['updated_topic']), stamp, self.updated)
        start = time.perf_counter()
        self.mapper.integrate(frame)
        self.seconds.append(time.perf_counter() - start)
        self.stamp = frame.stamp_ns
        self.publish(with_gaussians=publish_gaussians(self.mapper.frames, self.p['gaussians_every']))

    def publish(self, *, with_gaussians: bool) -> None:
        clouds, self.updated = map_messages.map_messages(
            self.mapper.clouds(), header=map_messages.map_header(self.stamp, self.p['map_frame']),
            frames=self.mapper.frames, dropped=self.dropped, seconds=self.seconds[-1], with_gaussians=with_gaussians)
        for name, msg in clouds.items():
            self.clouds[name] = msg
            self.sink.write(_topic(self.p[f'{name}_topic']), self.stamp, msg)
        self.sink.write(_topic(self.p['updated_topic']), self.stamp, self.updated)

    def save(self, folder: Path) -> list[Path]:
        """The save_map service: the files, then the saved map on the topics."""
        files = self.mapper.save(folder)
        if self.mapper.frames:
            self.publish(with_gaussians=True)
        return files

    def score(self, request: ScoreViewpoints.Request) -> ScoreViewpoints.Response:
        """The score_viewpoints service's answer, from the same conversions."""
        start = time.perf_counter()
        scores = self.mapper.score([pose_from_msg(m) for m in request.candidate_poses])
        scoring = self.mapper.config.scoring
        return map_messages.fill_scores(ScoreViewpoints.Response(frames_integrated=self.mapper.frames), scores,
                                        pixels=scoring.width * scoring.height, seconds=time.perf_counter() - start)


class _Skeleton:
    """The skeleton node's half: on a request, the graph, BEV and markers of the latest maps."""

    def __init__(self, p: dict, sink: Sink) -> None:
        self.p, self.sink = p, sink
        self.config = topology_config(p)
        self.rng = np.random.default_rng(p['seed'])
        self.trajectory: list[np.ndarray] = []

    def add_pose(self, msg) -> None:
        position = msg.pose.position
        self.trajectory.append(np.array([position.x, position.y, position.z]))

    def graph(self, request: DecisionRequest, mapping: _Mapping, header: Header) -> tuple[TopoGraph, BevImage]:
        """The graph and BEV answering ``request`` (the graph's timing fields say how long extraction and scoring took)."""
        view = messages.view_from_clouds(mapping.clouds, resolution=self.p['resolution'])
        prepared = prepare(view, pose_from_msg(request.robot_pose), config=self.config, rng=self.rng)
        scored, failure, scoring_seconds = None, 'nothing to score', 0.0
        if prepared.candidates:
            started = time.perf_counter()
            answer = mapping.score(ScoreViewpoints.Request(candidate_poses=[pose_msg(c) for c in prepared.candidates],
                                                           frames_required=request.frames_required))
            scoring_seconds = time.perf_counter() - started
            scored, failure = messages.scores_from_answer(answer, len(prepared.candidates)), None
        trajectory = np.array(self.trajectory).reshape(-1, 3)
        topology = finish(prepared, view, *(scored or (None, None)), trajectory=trajectory, config=self.config,
                          failure=failure or '')
        graph = messages.graph_msg(topology, header=header, episode_id=request.episode_id, step_id=request.step_id,
                                   kind=self.p['graph_kind'], scoring_time=scoring_seconds)
        stamp = header.stamp.sec * 1_000_000_000 + header.stamp.nanosec
        gaussians = messages.gaussian_columns(mapping.clouds.get('gaussians'))
        bev = messages.bev_msg(messages.graph_bev(view, gaussians, trajectory, size=self.p['bev_size']), header=header,
                               step_id=request.step_id)
        self.sink.write(_topic(self.p['graph_topic']), stamp, graph)
        self.sink.write(_topic(self.p['bev_topic']), stamp, bev)
        self.sink.write(_topic(self.p['markers_topic']), stamp, messages.markers(topology, header=header))
        return graph, bev


class _Policy:
    """The policy node's half: request, decide, plan, record, and when the episode ends."""

    def __init__(self, p: dict, sink: Sink) -> None:
        self.p, self.sink = p, sink
        self.policy = make_policy(p['policy'], epsilon=p['epsilon'])
        self.rng = np.random.default_rng(p['seed'])
        self.records: list[DecisionRecord] = []
        self.open: DecisionRecord | None = None
        self.path_at_goal = 0.0

    def close(self, status: EpisodeStatus, *, complete: bool, stamp_ns: int) -> None:
        if self.open is None:
            return
        record = decision.close_record(self.open, travel_cost=status.path_length - self.path_at_goal, complete=complete)
        self.records.append(record)
        self.sink.write(_topic(self.p['record_topic']), stamp_ns, record)
        self.open = None


def _ask(settings: Settings, step: int, status: EpisodeStatus, pose, bridge: _Bridge, skeleton: _Skeleton,
         mapping: _Mapping) -> tuple[DecisionRequest, TopoGraph, BevImage]:
    """The policy's decision request for the map of every frame so far, and the skeleton's graph and BEV for it."""
    header = Header(stamp=bridge.stamp(), frame_id=settings.policy['map_frame'])
    request = DecisionRequest(header=header, episode_id=status.episode_id, step_id=step,
                              frames_required=status.frames_used, robot_pose=pose)
    bridge.sink.write(_topic(settings.policy['request_topic']), bridge.now_ns(), request)
    return request, *skeleton.graph(request, mapping, header)


def run_episode(settings: Settings, *, sink: Sink, on_frame: Callable[[int, int], None] | None = None) -> EpisodeSummary:
    """One episode until the graph offers no reachable viewpoint, the budget is spent or the robot stalls."""
    started = time.perf_counter()
    bridge, mapping = _Bridge(settings.sim_bridge, sink), _Mapping(settings.mapping, sink)
    skeleton, policy = _Skeleton(settings.skeleton, sink), _Policy(settings.policy, sink)
    timings = Timings([], [], [], mapping.seconds)
    latest: dict = {}

    def took(out: dict) -> None:
        latest.update(out)
        skeleton.add_pose(out['pose'])
        mapping.integrate(out)
        if on_frame:
            on_frame(bridge.robot.frames_used, bridge.robot.frame_budget)
    took(bridge.frame(np.zeros(3)))
    step, stalled, blocked, ending, terminal = 0, 0, [], '', False
    while not ending:
        step += 1
        status, now = bridge.status(), bridge.now_ns()
        requested = time.perf_counter()
        request, graph, bev = _ask(settings, step, status, latest['pose'].pose, bridge, skeleton, mapping)
        chosen_at = time.perf_counter()
        chosen = decision.decide(graph, request.robot_pose, policy=policy.policy, rng=policy.rng, blocked=blocked,
                                 completion_share=settings.policy['completion_share'], bev=decision.bev_array(bev))
        selection_seconds = time.perf_counter() - chosen_at
        policy.close(status, complete=chosen.terminal, stamp_ns=now)
        if chosen.ending:
            ending, terminal = chosen.ending, chosen.terminal
            break
        plan, goal = decision.motion_messages(chosen, request.header)
        sink.write(_topic(settings.policy['plan_topic']), now, plan)
        sink.write(_topic(settings.policy['goal_topic']), now, goal)
        policy.path_at_goal, frames_at_goal = status.path_length, status.frames_used
        policy.open = decision.open_record(chosen, graph, header=request.header, episode_id=status.episode_id,
                                           step_id=step, policy=policy.policy.name,
                                           decision_time=time.perf_counter() - requested,
                                           selection_time=selection_seconds)
        timings.graph.append(graph.graph_time)
        timings.scoring.append(graph.scoring_time)
        timings.selection.append(selection_seconds)
        bridge.follow(plan, took)
        verdict = decision.after_motion(bridge.status(), chosen, start=pose_from_msg(request.robot_pose).position,
                                        frames_at_goal=frames_at_goal, stalled=stalled, blocked=blocked,
                                        max_stalled=settings.policy['max_stalled'], step=settings.policy['step'])
        stalled, blocked, ending = verdict.stalled, verdict.blocked, verdict.ending
        if ending:
            policy.close(bridge.status(), complete=False, stamp_ns=bridge.now_ns())
    folder = settings.policy['map_directory']
    map_files = mapping.save(Path(folder)) if folder else []
    robot = bridge.robot
    trajectory = np.array(skeleton.trajectory).reshape(-1, 3)
    return EpisodeSummary(settings.sim_bridge['episode_id'], bridge.scene.name, settings.sim_bridge['seed'],
                          policy.policy.name, robot.frames_used, robot.path_length, step, ending, terminal, trajectory,
                          policy.records, timings,
                          time.perf_counter() - started, mapping.mapper.surfels.surfels(), map_files)
