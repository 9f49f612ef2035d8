"""The skeleton node's work per message and per request without ROS: the one copy the node and the headless runner call.

It keeps the latest complete map (map_updated and its clouds paired by stamp) and the
camera trajectory, and answers a decision request in two halves around the mapping
node's scoring: ``begin`` checks the map and the robot pose, extracts the graph and
samples candidates; ``finish`` takes the scores (or why there are none) and builds
the graph, BEV and marker messages. A status that names a new episode starts a new
trajectory and leaves out the old episode's map; a request waits for the status and the
map of its episode. Message classes in and out, no Node.
"""

from __future__ import annotations

from typing import Callable, NamedTuple

import numpy as np
from asr_msgs.msg import BevImage, DecisionRequest, EpisodeStatus, MapUpdated, TopoGraph
from asr_msgs.srv import ScoreViewpoints
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header
from visualization_msgs.msg import MarkerArray

from asr_common import logs, names
from asr_common.episodes import EpisodeWatch
from asr_common.logs import LogLine
from asr_common.ros_convert import pose_from_msg, pose_msg, stamp_ns
from asr_common.sync import Dropped, Matched, StampSync
from asr_skeleton import messages
from asr_skeleton.bev import GaussianColumns
from asr_skeleton.params import SkeletonConfig
from asr_skeleton.topology import MapView, Prepared, finish, prepare, with_surfaces

MAP_CLOUDS = names.CLOUDS[:-1]  # published with every map update, with its stamp; the Gaussians only every few


class Begun(NamedTuple):
    """A request whose graph is extracted and whose candidates wait for their scores."""

    request: DecisionRequest
    view: MapView  # as the mapping node sent it (the BEV shows it)
    prepared: Prepared
    scoring: ScoreViewpoints.Request | None  # None: there is no candidate to score
    planning: MapView  # the view with the Gaussians' surfaces as obstacles (``with_surfaces``), planned on
    gaussians: GaussianColumns
    problems: list[LogLine]  # about reading the Gaussians


class GraphOutput(NamedTuple):
    """What answering one request publishes, and what to log."""

    graph: TopoGraph
    bev: BevImage | None  # None for an empty graph
    markers: MarkerArray
    log: list[LogLine]


class SkeletonCore:
    """The latest complete map, the trajectory, and the two halves of answering a request."""

    def __init__(self, config: SkeletonConfig) -> None:
        self.config = config
        self.rng = np.random.default_rng(config.seed)
        self.clouds: dict[str, PointCloud2] = {}  # of the latest complete map update, and the latest Gaussians
        self.update: MapUpdated | None = None  # the latest complete map update
        self.latest_frames = 0  # the latest map update's frame count, complete or not
        self.episodes = EpisodeWatch()
        self._poses: list[tuple[int, np.ndarray]] = []  # the trajectory: stamp and camera position
        self._maps = StampSync(pivot='updated', tolerances={name: 0 for name in MAP_CLOUDS},
                               hold_ns=int(config.sync_timeout * 1e9), latest_only=True,
                               labels={'updated': 'map update', **{n: f'{n} cloud' for n in MAP_CLOUDS}})

    @property
    def waiting(self) -> int:
        """Map updates still waiting for a cloud."""
        return self._maps.pending

    def add_cloud(self, name: str, msg: PointCloud2, *, now_ns: int) -> list[LogLine]:
        if name not in MAP_CLOUDS:
            self.clouds[name] = msg
            return []
        return self._take(self._maps.add(name, stamp_ns(msg.header), msg, now_ns=now_ns))

    def add_update(self, msg: MapUpdated, *, now_ns: int) -> list[LogLine]:
        self.latest_frames = msg.frames_integrated
        if not msg.frames_integrated:  # before the first frame there are no clouds to pair with
            return []
        return self._take(self._maps.add('updated', stamp_ns(msg.header), msg, now_ns=now_ns))

    def expire(self, *, now_ns: int) -> list[LogLine]:
        return self._take(self._maps.expire(now_ns=now_ns))

    def _take(self, results: list[Matched | Dropped]) -> list[LogLine]:
        log = []
        for result in results:
            if isinstance(result, Dropped):
                log.append(logs.warning(f'A map update is incomplete and left out: {result.reason}'))
                continue
            self.update = result.parts['updated']
            self.clouds.update({name: result.parts[name] for name in MAP_CLOUDS})
        return log

    @property
    def trajectory(self) -> list[np.ndarray]:
        """The camera positions of the current episode, oldest first."""
        return [position for _, position in self._poses]

    def add_pose(self, msg) -> list[LogLine]:
        """A camera pose of the trajectory (one that is not finite is dropped with a log line, one of an episode that
        is over is left out)."""
        p = msg.pose.position
        if not np.all(np.isfinite([p.x, p.y, p.z])):
            return [logs.error('Dropped a camera pose: its position is NaN or infinite')]
        if not self.episodes.is_over(stamp_ns(msg.header)):
            self.episodes.note(stamp_ns(msg.header))
            self._poses.append((stamp_ns(msg.header), np.array([p.x, p.y, p.z])))
        return []

    def on_status(self, msg: EpisodeStatus, *,
                  next_config: Callable[[], SkeletonConfig] | None = None) -> list[LogLine]:
        """A status of the bridge; one naming a new episode starts afresh, as a new node would: the trajectory from
        the episode's first stamp on, no map until one of the new episode comes, the candidates' random stream
        (with ``next_config()``'s seed and settings when given: the node's parameters now)."""
        start, refused = self.episodes.take(msg)
        if start is None:
            return refused
        if start.follows:  # what came before the first status is the first episode's own
            self.config = next_config() if next_config is not None else self.config
            self._poses = [(stamp, p) for stamp, p in self._poses if stamp >= start.stamp_ns]
            self.rng = np.random.default_rng(self.config.seed)
            if self.update is not None and self.update.episode_id not in ('', start.episode_id):
                self.clouds, self.update, self.latest_frames = {}, None, 0
        return [logs.info(f"Graphs for episode '{start.episode_id}'")]

    def map_ready(self, request: DecisionRequest) -> bool:
        """Whether the complete map of the request's episode has taken (integrated or dropped) the frames it asks
        for (a map without an episode id, from a mapper that saw no status, counts as any episode's) and the
        trajectory holds a camera pose for each of them."""
        return not self.not_ready(request)

    def not_ready(self, request: DecisionRequest) -> str:
        """Why the request cannot be answered yet; '' when it can."""
        if self.episodes.current is not None and self.episodes.episode_id != request.episode_id:
            return f"the request is of episode '{request.episode_id}', the bridge's is '{self.episodes.episode_id}'"
        if self.update is not None and self.update.episode_id not in ('', request.episode_id):
            return f"the map is of episode '{self.update.episode_id}', the request of '{request.episode_id}'"
        taken = self.update.frames_integrated + self.update.frames_dropped if self.update is not None else 0
        if self.update is None or taken < request.frames_required:
            return f'the map holds {self.latest_frames} frames, not the {request.frames_required} asked for'
        if len(self._poses) < request.frames_required:  # the robot's edges and the features need its latest pose
            return (f'the trajectory holds {len(self._poses)} camera poses, not those of the '
                    f'{request.frames_required} frames asked for')
        return ''

    def begin(self, request: DecisionRequest, *, header: Header) -> Begun | GraphOutput:
        """The graph and candidates for ``request``; an empty graph when the map or robot pose is unusable."""
        try:
            view = messages.view_from_clouds(self.clouds, resolution=self.config.resolution)
            robot = pose_from_msg(request.robot_pose)
            if not (np.all(np.isfinite(robot.position)) and np.all(np.isfinite(robot.rotation))):
                raise ValueError('the robot pose has NaN or infinite values')
        except (messages.CloudError, KeyError, ValueError) as exc:
            return self.partial(request, f'cannot read the map or the robot pose: {exc}', header=header)
        try:
            gaussians, problems = messages.gaussian_columns(self.clouds.get('gaussians')), []
        except messages.CloudError as exc:
            gaussians = messages.gaussian_columns(None)
            problems = [logs.error(f'The Gaussians cloud is unusable for planning and the BEV ({exc}); it is left out')]
        planning = with_surfaces(view, gaussians.means, gaussians.opacities,
                                 count=self.config.topology.surface_gaussians)
        prepared = prepare(planning, robot, config=self.config.topology, rng=self.rng)
        scoring = None if not prepared.candidates else ScoreViewpoints.Request(
            candidate_poses=[pose_msg(c) for c in prepared.candidates], frames_required=request.frames_required,
            information_gain=self.config.information_gain)
        return Begun(request, view, prepared, scoring, planning, gaussians, problems)

    def finish(self, begun: Begun, answer: ScoreViewpoints.Response | None, *, header: Header, failure: str = '',
               scoring_time: float = 0.0) -> GraphOutput:
        """The graph with the candidates' scores from ``answer``; without candidates when there is none.

        ``failure`` says why there is no answer (a service that is down, a timeout).
        """
        request, view, prepared = begun.request, begun.view, begun.prepared
        scored, log = None, list(begun.problems)
        if begun.scoring is None:
            failure = 'nothing to score'
        elif answer is not None and answer.success:
            try:
                scored = messages.scores_from_answer(answer, len(prepared.candidates))
            except ValueError as exc:
                failure = str(exc)
        else:
            failure = answer.message if answer is not None else failure or 'no answer'
        if scored is None and prepared.candidates:
            log.append(logs.error(f'Step {request.step_id}: scoring failed ({failure}); the graph has no candidates'))
        scores, roi_sets = scored if scored else (None, None)
        trajectory = np.array(self.trajectory).reshape(-1, 3)
        topology = finish(prepared, begun.planning, scores, roi_sets, trajectory=trajectory,
                          config=self.config.topology, failure=failure if scored is None else '')
        bev = messages.graph_bev(view, begun.gaussians, trajectory, size=self.config.bev_size)
        text = (f'Step {request.step_id}: {len(topology.positions)} nodes, {len(topology.edges)} edges, '
                f'{len(topology.candidate_nodes)} candidates in '
                f'{topology.graph_seconds + topology.candidate_seconds:.2f} s')
        log.append(logs.warning(f'{text} (partial: {topology.status})') if topology.partial else logs.info(text))
        return GraphOutput(
            graph=messages.graph_msg(topology, header=header, episode_id=request.episode_id, step_id=request.step_id,
                                     kind=self.config.graph_kind, scoring_time=scoring_time),
            bev=messages.bev_msg(bev, header=header, step_id=request.step_id),
            markers=messages.markers(topology, header=header), log=log)

    def partial(self, request: DecisionRequest, reason: str, *, header: Header) -> GraphOutput:
        """An empty graph marked partial with ``reason``, and markers that clear the last graph."""
        graph = TopoGraph(header=header, episode_id=request.episode_id, step_id=request.step_id,
                          graph_kind=self.config.graph_kind, partial=True, status=reason)
        clear = MarkerArray(markers=[messages.Marker(header=header, ns='graph', id=0,
                                                     action=messages.Marker.DELETEALL)])
        line = logs.error(f'Step {request.step_id}: {reason}; publishing an empty graph')
        return GraphOutput(graph, None, clear, [line])
