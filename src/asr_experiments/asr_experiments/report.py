"""An episode's report from its bag: the last BEV with the skeleton graph, candidates and trajectory,
and curves over frames.

Completeness over frames is measured from each recorded Gaussians cloud against the
simulated scene's surface (the scene named in episode_status), and the frames' coverage
from the recorded camera poses re-rendered in that scene, so both need the scene;
everything else comes from the bag alone.
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from rosbags.highlevel import AnyReader  # noqa: E402

from asr_common.errors import BagError  # noqa: E402
from asr_common.ros_convert import pose_from_msg  # noqa: E402
from asr_experiments.coverage import Coverage, frames_coverage  # noqa: E402
from asr_experiments.map_quality import completeness_accuracy  # noqa: E402
from asr_sim_bridge.sim.scene import Scene  # noqa: E402
from asr_skeleton.messages import cloud_columns  # noqa: E402

TOPICS = ('/camera_pose', '/episode_status', '/map_updated', '/decision_record', '/graph', '/bev', '/gaussians')


class EpisodeTrace(NamedTuple):
    """What a report shows, read from a bag."""

    positions: np.ndarray  # (F, 3) camera positions per frame
    poses: list  # (F,) camera poses (asr_common.geometry.Pose) per frame
    status: object  # the last episode_status
    path: tuple[np.ndarray, np.ndarray]  # frames and path length along the path (metres) at each status
    updates: list  # map_updated messages
    records: list  # decision_record messages
    graph: object | None  # the last graph
    bev: object | None  # the last BEV image
    clouds: list[tuple[int, np.ndarray]]  # (frames integrated, Gaussian centres) per recorded Gaussians cloud


def read_trace(bag: Path) -> EpisodeTrace:
    """The report's messages from ``bag``; BagError if it is not a readable episode bag."""
    topics: dict[str, list] = {name: [] for name in TOPICS}
    frames_at: list[tuple[int, int]] = []  # (log time, frames integrated), to date the clouds
    try:
        with AnyReader([Path(bag)]) as reader:
            wanted = [c for c in reader.connections if c.topic in TOPICS]
            for connection, timestamp, raw in reader.messages(connections=wanted):
                msg = reader.deserialize(raw, connection.msgtype)
                if connection.topic == '/gaussians':
                    columns = cloud_columns(msg, ('x', 'y', 'z'))
                    frames = frames_at[-1][1] if frames_at else 0
                    topics['/gaussians'].append((frames, np.stack([columns[k] for k in 'xyz'], 1)))
                    continue
                if connection.topic == '/map_updated':
                    frames_at.append((timestamp, msg.frames_integrated))
                topics[connection.topic].append(msg)
    except Exception as exc:  # rosbags raises many kinds for a bad bag; the user needs one sentence
        raise BagError(f"Cannot read the episode bag '{bag}': {exc}") from None
    if not topics['/episode_status'] or not topics['/camera_pose']:
        raise BagError(f"'{bag}' holds no episode: it has no /episode_status or /camera_pose messages.")
    poses = [pose_from_msg(m.pose) for m in topics['/camera_pose']]
    positions = np.array([p.position for p in poses])
    statuses = topics['/episode_status']
    path = (np.array([s.frames_used for s in statuses]), np.array([s.path_length for s in statuses]))
    return EpisodeTrace(positions, poses, statuses[-1], path, topics['/map_updated'], topics['/decision_record'],
                        (topics['/graph'] or [None])[-1], (topics['/bev'] or [None])[-1], topics['/gaussians'])


def completeness_curve(trace: EpisodeTrace, scene: Scene, *, points: int = 50_000) -> tuple[np.ndarray, np.ndarray]:
    """Frames and completeness at 5 cm of each recorded Gaussians cloud."""
    surface = scene.observable_surface_points(points)
    frames = np.array([f for f, _ in trace.clouds])
    values = np.array([completeness_accuracy(c, surface)[0] if len(c) else 0.0 for _, c in trace.clouds])
    return frames, values


def coverage_curve(trace: EpisodeTrace, scene: Scene) -> Coverage:
    """The frames' coverage of the observable surface after each recorded frame."""
    return frames_coverage(scene, trace.poses)


def _bev_panel(ax, trace: EpisodeTrace) -> None:
    bev = trace.bev
    if bev is not None:
        data = np.asarray(bev.data, float).reshape(len(bev.channels), bev.height, bev.width)
        channel = {name: k for k, name in enumerate(bev.channels)}
        image = np.dstack([data[channel[c]] for c in ('red', 'green', 'blue')])
        shade = 0.25 * data[channel['known']][..., None]  # known but uncoloured space in grey
        image = np.where(image.sum(-1, keepdims=True) > 0, image, shade)
        x0, y0 = bev.origin.position.x, bev.origin.position.y
        ax.imshow(image, origin='lower',
                  extent=(x0, x0 + bev.width * bev.resolution, y0, y0 + bev.height * bev.resolution))
    graph = trace.graph
    if graph is not None and len(graph.node_positions):
        nodes = np.array([[p.x, p.y] for p in graph.node_positions])
        for a, b in zip(graph.edge_sources, graph.edge_targets):
            ax.plot(*nodes[[a, b]].T, color='#4060ff', lw=0.6, alpha=0.7)
        types = np.asarray(graph.node_types)
        ax.scatter(*nodes[types == 0].T, s=6, color='#a0a0ff', label='skeleton nodes', zorder=3)
        ax.scatter(*nodes[types == 1].T, s=18, color='#20d040', label='candidates', zorder=3)
    ax.plot(*trace.positions[:, :2].T, color='#ff4040', lw=1.2, label='trajectory', zorder=4)
    ax.scatter(*trace.positions[-1, :2], s=40, color='#ff4040', marker='*', zorder=5)
    ax.set_aspect('equal')
    ax.set_xlabel('x (m)')
    ax.set_ylabel('y (m)')
    ax.legend(loc='upper right', fontsize=7)
    ax.set_title('last BEV: colour of the map, skeleton graph, candidates, trajectory', fontsize=9)


def plot_report(trace: EpisodeTrace, output: Path, *, completeness: tuple[np.ndarray, np.ndarray] | None,
                coverage: Coverage | None = None) -> Path:
    """Write the PNG report."""
    figure = plt.figure(figsize=(13, 6.5))
    grid = figure.add_gridspec(3, 2, width_ratios=(1.2, 1.0))
    _bev_panel(figure.add_subplot(grid[:, 0]), trace)
    frames = np.array([u.frames_integrated for u in trace.updates])
    top = figure.add_subplot(grid[0, 1])
    if coverage is not None and len(coverage.curve):
        top.plot(np.arange(1, len(coverage.curve) + 1), coverage.curve, label="frames' coverage")
    if completeness is not None and len(completeness[0]):
        top.plot(*completeness, marker='o', ms=3, label='map completeness')
    top.set_ylim(0, 1)
    top.set_ylabel('share of surface')
    top.legend(fontsize=7)
    middle = figure.add_subplot(grid[1, 1], sharex=top)
    middle.plot(frames, [u.num_frontiers for u in trace.updates], label='frontier voxels')
    middle.plot(frames, [u.num_rois for u in trace.updates], label='ROIs')
    middle.legend(fontsize=7)
    bottom = figure.add_subplot(grid[2, 1], sharex=top)
    bottom.plot(*trace.path, label='path length (m)')
    bottom.set_xlabel('frames')
    bottom.legend(fontsize=7)
    status = trace.status
    figure.suptitle(f"{status.episode_id}: {status.scene} (seed {status.seed}), {status.frames_used} frames, "
                    f'{status.path_length:.1f} m, {len(trace.records)} decisions', fontsize=11)
    figure.tight_layout()
    output.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(output, dpi=110)
    plt.close(figure)
    return output


def episode_lines(trace: EpisodeTrace, completeness: tuple[np.ndarray, np.ndarray] | None,
                  coverage: Coverage | None = None) -> list[str]:
    """The episode's metrics as lines of text."""
    status, records = trace.status, trace.records
    times = [r.decision_time for r in records]
    ended = 'complete (terminal bonus)' if records and records[-1].terminal else 'not complete'
    lines = [f'episode {status.episode_id} on {status.scene} (seed {status.seed}): {status.frames_used} of '
             f'{status.frame_budget} frames, path {status.path_length:.2f} m, {len(records)} decisions, {ended}',
             f'return {sum(r.reward for r in records):.2f} (eq. 1, R_f = 100, lambda = 1); '
             f'decision time {np.mean(times) if times else 0.0:.2f} s mean']
    if completeness is not None and len(completeness[1]):
        lines.append(f'completeness at 5 cm: {completeness[1][-1]:.3f} '
                     f'(last Gaussians cloud, frame {completeness[0][-1]})')
    if coverage is not None:
        lines.append(f"frames' coverage: {coverage.final:.3f} of the observable surface "
                     f'({100 * coverage.adding_share():.0f} % of the frames added new surface)')
    return lines
