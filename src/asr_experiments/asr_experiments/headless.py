"""Headless runner: one closed-loop episode in one process, without DDS, with the node graph's bag layout.

The four nodes' cores (bridge_core, mapping_core, graph_core and the policy loop) wired
as the node graph wires them: every message a node would publish goes to the bag and
to the cores that subscribe to it, in the order the node graph takes them (frame, map
update, decision request, graph, plan, motion). The parameters come from explore.launch.yaml's
parameter files and values over the nodes' tables, as the node graph gets them; no node module is
imported. With the mapping's fixed number of optimisation steps per frame, an episode gives the same
trajectory as the node graph for the same scene, seeds and policy.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Sequence
from pathlib import Path
from typing import Callable, NamedTuple

import numpy as np
from asr_msgs.msg import BevImage, DecisionRecord, DecisionRequest, EpisodeResult, TopoGraph
from std_msgs.msg import Header

from asr_common.geometry import Pose
from asr_common.logs import LogLine
from asr_common.node_config import launch_parameters
from asr_common.ros_convert import ns_of_time, pose_from_msg
from asr_experiments.episode_bag import Sink
from asr_experiments.settings import explore_launch
from asr_mapping.mapping_core import MappingCore
from asr_mapping.params import PARAMS as MAPPING_PARAMS
from asr_mapping.params import mapping_config
from asr_mapping.rasterizer import Surfels
from asr_policy import decision
from asr_policy.choice import Policy
from asr_policy.loop import Action, Ask, End, Move, PolicyLoop, Record, policy_of
from asr_policy.params import PARAMS as POLICY_PARAMS
from asr_policy.params import loop_config
from asr_policy.policies import check_information_gain
from asr_sim_bridge.bridge_core import BridgeCore, Output
from asr_sim_bridge.params import PARAMS as BRIDGE_PARAMS
from asr_sim_bridge.params import bridge_config, frames_config
from asr_sim_bridge.sim.scene import Scene
from asr_skeleton.graph_core import GraphOutput, SkeletonCore
from asr_skeleton.params import PARAMS as SKELETON_PARAMS
from asr_skeleton.params import skeleton_config

NODE_TABLES = {'sim_bridge': BRIDGE_PARAMS, 'mapping': MAPPING_PARAMS, 'skeleton': SKELETON_PARAMS,
               'policy': POLICY_PARAMS}
# What the mapping node takes of a frame, in the order the headless runner hands it over.
FRAME_PARTS = (('info', 'colour_info'), ('pose', 'pose'), ('colour', 'colour'), ('depth', 'depth'))


class Settings(NamedTuple):
    """The parameters each node of explore.launch.yaml would run with."""

    sim_bridge: dict
    mapping: dict
    skeleton: dict
    policy: dict


def load_settings(words: Sequence[str] = ()) -> Settings:
    """The four nodes' parameters in explore.launch.yaml, given its arguments (``profile:=reduced``) and
    overrides (``NODE:NAME:=VALUE``, asr_launch's --param) in ``words``."""
    launch, overrides = explore_launch(words)
    return Settings(**{node: launch_parameters(launch, node, params, overrides=overrides)
                       for node, params in NODE_TABLES.items()})


def episode_policy(settings: Settings) -> Policy:
    """The policy the settings name, made before anything runs.

    A bad name, a missing or unusable model file (ConfigError, CheckpointError) or a model trained
    on another graph kind than the skeleton's ``graph_kind`` (GraphKindError) is refused here, in
    one sentence, before a bag or a scene exists; so is the fisherrf policy when the skeleton does not ask
    for the information gain it scores by.
    """
    policy = policy_of(loop_config(settings.policy)._replace(graph_kind=settings.skeleton['graph_kind']))
    check_information_gain(policy, carried=settings.skeleton['information_gain'])
    return policy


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
    poses: list[Pose]  # the camera pose of each frame
    world: Scene  # the simulated scene the bridge rendered
    records: list[DecisionRecord]
    timings: Timings
    wall_seconds: float
    surfels: Surfels  # the final map
    map_files: list[Path]  # saved when the policy's map_directory is set


class _Episode:
    """The cores of one episode, and the messages between them."""

    def __init__(self, settings: Settings, sink: Sink, on_frame: Callable[[int, int], None] | None,
                 policy: Policy) -> None:
        self.settings, self.sink, self.on_frame = settings, sink, on_frame
        bridge = settings.sim_bridge
        self.bridge = BridgeCore(bridge_config(bridge), frames=frames_config(bridge), episode_id=bridge['episode_id'])
        self.mapping = MappingCore(mapping_config(settings.mapping))
        self.skeleton = SkeletonCore(skeleton_config(settings.skeleton))
        self.loop = PolicyLoop(loop_config(settings.policy), header=lambda: self._header('policy'), policy=policy)
        self.actions: deque[Action] = deque()
        self.mapping_seconds: list[float] = []
        self.poses: list[Pose] = []

    def _header(self, node: str) -> Header:
        return Header(stamp=self.bridge.stamp(), frame_id=getattr(self.settings, node)['map_frame'])

    def _write(self, node: str, topic_param: str, msg: object) -> None:
        stamp = self.bridge.stamp()
        name = '/clock' if topic_param == 'clock_topic' else getattr(self.settings, node)[topic_param]
        topic = '/' + name.lstrip('/')
        self.sink.write(topic, ns_of_time(stamp), msg)

    def run(self) -> End:
        self._bridge_output(self.bridge.frame())
        while True:
            if self.actions:
                action = self.actions.popleft()
                if isinstance(action, End):
                    return action
                self._act(action)
            elif (output := self.bridge.tick()) is not None:
                self._bridge_output(output)
            else:
                return End('nothing more happened: the bridge is idle and the policy waits', False,
                           self.bridge.robot.frames_used)

    def _act(self, action: Action) -> None:
        if isinstance(action, Ask):
            self._write('policy', 'request_topic', action.request)
            graph, bev = self._graph(action.request)
            self.actions.extend(self.loop.on_graph(graph, decision.bev_array(bev) if bev is not None else None))
        elif isinstance(action, Move):
            self._write('policy', 'plan_topic', action.plan)
            self._write('policy', 'goal_topic', action.goal)
            self._bridge_output(self.bridge.start([s.pose for s in action.plan.poses], 'path',
                                                    frame_id=action.plan.header.frame_id))
        elif isinstance(action, Record):
            self._write('policy', 'record_topic', action.record)
        elif not isinstance(action, LogLine):
            raise TypeError(f'unknown action {action!r}')

    def _bridge_output(self, output: Output) -> None:
        """The bridge's messages to the bag, then to the mapping, skeleton and policy, as they subscribe."""
        for name, msg in output.messages.items():
            self._write('sim_bridge', f'{name}_topic', msg)
        messages = output.messages
        if 'pose' in messages:
            self._frame(messages)
            self.poses.append(pose_from_msg(messages['pose'].pose))
            self.skeleton.add_pose(messages['pose'])
            self.actions.extend(self.loop.on_pose(messages['pose']))
            if self.on_frame:
                self.on_frame(self.bridge.robot.frames_used, self.bridge.robot.frame_budget)
        if 'status' in messages:
            self.actions.extend(self.loop.on_status(messages['status']))

    def _frame(self, messages: dict) -> None:
        """The mapping node's intake of one frame, its integration, and the map updates the skeleton takes."""
        dropped = []
        for kind, name in FRAME_PARTS:
            try:
                dropped += self.mapping.add(kind, messages[name], now_ns=0)
            except ValueError:
                continue  # as the node: the message is dropped, its frame waits for another pose
        if dropped:
            self._map_update({}, self.mapping.drop_update())
        while self.mapping.ready:
            output = self.mapping.integrate_next()
            self.mapping_seconds.append(output.updated.update_time)
            self._map_update(output.clouds, output.updated)

    def _map_update(self, clouds: dict, updated) -> None:
        for name, msg in clouds.items():
            self._write('mapping', f'{name}_topic', msg)
            self.skeleton.add_cloud(name, msg, now_ns=0)
        self._write('mapping', 'updated_topic', updated)
        self.skeleton.add_update(updated, now_ns=0)

    def _graph(self, request: DecisionRequest) -> tuple[TopoGraph, BevImage | None]:
        """The skeleton node's answer to ``request``, with the mapping core scoring the candidates."""
        header = self._header('skeleton')
        reason = self.skeleton.not_ready(request)
        if reason:
            out: GraphOutput = self.skeleton.partial(request, reason, header=header)
        else:
            begun = self.skeleton.begin(request, header=header)
            if isinstance(begun, GraphOutput):
                out = begun
            else:
                answer, started = None, time.perf_counter()
                if begun.scoring is not None:
                    answer = self.mapping.score(begun.scoring)
                out = self.skeleton.finish(begun, answer, header=header, scoring_time=time.perf_counter() - started)
        self._write('skeleton', 'graph_topic', out.graph)
        if out.bev is not None:
            self._write('skeleton', 'bev_topic', out.bev)
        self._write('skeleton', 'markers_topic', out.markers)
        return out.graph, out.bev

    def write_result(self, end: End, map_files: list[Path]) -> None:
        """The policy node's episode_result."""
        self._write('policy', 'result_topic', EpisodeResult(
            header=self._header('policy'), episode_id=self.bridge.episode_id, ending=end.why, terminal=end.terminal,
            frames_used=end.frames_used, steps=self.loop.step, map_saved=bool(map_files),
            map_files=[str(f) for f in map_files]))

    def save_map(self, folder: str) -> list[Path]:
        """The save_map service: the files, then the saved map on the topics."""
        response, output = self.mapping.save(folder)
        if not response.success:
            raise OSError(response.message)
        if output is not None:
            self._map_update(output.clouds, output.updated)
        return [Path(f) for f in response.files]


def run_episode(settings: Settings, *, sink: Sink, on_frame: Callable[[int, int], None] | None = None,
                policy: Policy | None = None, on_scene: Callable[[Scene], None] | None = None) -> EpisodeSummary:
    """One episode until the graph offers no reachable viewpoint, the budget is spent or the robot stalls.

    ``policy``: ``episode_policy(settings)``, made by the caller to refuse bad settings early (made here if None).
    ``on_scene`` is told the scene once it is loaded, before the first frame (to log its notes).
    """
    started = time.perf_counter()
    episode = _Episode(settings, sink, on_frame, policy if policy is not None else episode_policy(settings))
    if on_scene is not None:
        on_scene(episode.bridge.scene)
    end = episode.run()
    folder = settings.policy['map_directory']
    map_files = episode.save_map(folder) if folder else []
    episode.write_result(end, map_files)
    records, robot = episode.loop.records, episode.bridge.robot
    timings = Timings(graph=[r.graph_time for r in records], scoring=[r.scoring_time for r in records],
                      selection=[r.selection_time for r in records], mapping=episode.mapping_seconds)
    return EpisodeSummary(
        episode_id=episode.bridge.episode_id, scene=episode.bridge.scene.name, seed=settings.sim_bridge['seed'],
        policy=episode.loop.policy.name, frames=robot.frames_used, path_length=robot.path_length,
        steps=episode.loop.step, ending=end.why, terminal=end.terminal,
        trajectory=np.array(episode.skeleton.trajectory).reshape(-1, 3), poses=episode.poses,
        world=episode.bridge.scene, records=records, timings=timings,
        wall_seconds=time.perf_counter() - started, surfels=episode.mapping.mapper.surfels.surfels(),
        map_files=map_files)
