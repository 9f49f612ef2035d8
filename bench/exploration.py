"""Exploration apart from mapping: frames' coverage, map completeness and where the decisions went.

Runs headless episodes (no bag) of each policy on validation scenes of a built-in family
(never on Table I's test scenes: they are held out here) and prints, per episode and on average:

- frames' coverage: the share of the observable surface the frames' own depth points
  reach (``asr_experiments.coverage``), and the map's completeness at 5 cm;
- the share of frames that added new surface (at least 0.1 % of it);
- candidate locality: the mean share of each graph's candidates lying more than 3 m
  from the robot, and the mean distance of the farthest one;
- blocked motions: the motions the bridge stopped short (an obstacle the map did not show);
- revisits: the share of decisions whose goal looks at a point that at least 3 earlier
  frames already saw (the point the goal's optical axis hits, checked against each
  earlier frame's depth), and the share of decisions whose utility came mostly from
  the low-confidence (exploitation) term;
- frames and coverage at given checkpoints (``--at``), e.g. 96 for the scripted tour;
- with ``--tour``, the scripted tour of the same scene (``asr_sim_bridge.sim.tour``: every
  room, nearest first, a ring of outward views in each) as a yardstick: its frames and
  coverage, the policy's coverage after as many frames and the ratio of the two, and the
  tour's coverage at each checkpoint (a tour that has ended keeps its last figure).

    source scripts/env.sh && python bench/exploration.py --scene apartment --scenes 2 --budget 200
    python bench/exploration.py --scene two_room --budget 120 --reduced --policies activegs
    python bench/exploration.py --scene apartment --scenes 5 --reduced --policies activegs --tour --at 96
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np
import open3d as o3d
from asr_msgs.msg import EpisodeStatus
from tqdm import tqdm

from asr_common.ros_convert import pose_from_msg
from asr_common.threads import limit_threads
from asr_experiments.coverage import frames_coverage
from asr_experiments.headless import load_settings, run_episode
from asr_experiments.map_quality import completeness_accuracy
from asr_experiments.paired import mean_interval
from asr_policy.policies import EXPLORATION_WEIGHT
from asr_sim_bridge.sim.builtin_scenes import HOLD_OUT_VARIABLE, SeedFamily, seed_for
from asr_sim_bridge.sim.camera import RgbdCamera, sim_camera
from asr_sim_bridge.sim.tour import tour_frames


class Capture:
    """A sink that keeps the graphs and decision records an episode publishes."""

    def __init__(self) -> None:
        self.graphs, self.records, self.blocked = {}, [], set()

    def write(self, topic: str, stamp_ns: int, msg: object) -> None:
        if topic == '/graph':
            self.graphs[msg.step_id] = msg
        elif topic == '/decision_record':
            self.records.append(msg)
        elif topic == '/episode_status' and msg.last_outcome == EpisodeStatus.OUTCOME_BLOCKED:
            self.blocked.add(msg.motions)  # the motions the bridge stopped short

    def close(self) -> None:
        pass


def locality(graphs: dict) -> tuple[float, float]:
    """Mean share of candidates over 3 m from the robot, mean distance of the farthest candidate."""
    far, farthest = [], []
    for graph in graphs.values():
        if not len(graph.candidate_nodes):
            continue
        nodes = np.array([[p.x, p.y, p.z] for p in graph.node_positions])
        distance = np.linalg.norm(nodes[list(graph.candidate_nodes)] - nodes[graph.robot_node], axis=1)
        far.append(float((distance > 3.0).mean()))
        farthest.append(float(distance.max()))
    return (float(np.mean(far)), float(np.mean(farthest))) if far else (0.0, 0.0)


def revisits(scene, poses, records, graphs, *, size: int = 64, seen_by: int = 3) -> tuple[float, float]:
    """Share of decisions looking at a point ``seen_by`` earlier frames saw; share driven by exploitation."""
    model = sim_camera(width=size, height=size)
    k, camera = model.intrinsics, RgbdCamera(scene, model)
    depths = [camera.render(p).depth for p in poses]
    caster = scene.raycasting_scene()
    positions = np.array([p.position for p in poses])
    revisited, exploiting = [], []
    for record in records:
        goal = pose_from_msg(record.goal)
        ray = np.array([[*goal.position, *goal.forward]], np.float32)
        t = float(caster.cast_rays(o3d.core.Tensor(ray))['t_hit'].numpy()[0])
        graph = graphs.get(record.step_id)
        if graph is not None and 0 <= record.chosen_candidate < len(graph.candidate_exploration):
            explore = EXPLORATION_WEIGHT * graph.candidate_exploration[record.chosen_candidate]
            exploiting.append(float(graph.candidate_exploitation[record.chosen_candidate] > explore))
        if not np.isfinite(t) or t > model.depth_max:
            revisited.append(0.0)
            continue
        point = goal.position + t * goal.forward
        count = 0
        for f in range(_frame_index(positions, goal.position)):
            local = poses[f].rotation.T @ (point - poses[f].position)
            if local[2] <= model.depth_min or local[2] > model.depth_max:
                continue
            u, v = k.fx * local[0] / local[2] + k.cx, k.fy * local[1] / local[2] + k.cy
            if 0 <= u < size and 0 <= v < size and abs(depths[f][int(v), int(u)] - local[2]) < 0.15:
                count += 1
        revisited.append(float(count >= seen_by))
    return (float(np.mean(revisited)) if revisited else 0.0, float(np.mean(exploiting)) if exploiting else 0.0)


def tour_yardstick(scene, curve: np.ndarray, *, budget: int, at: list[int]) -> dict:
    """The scripted tour's frames and coverage beside a policy's coverage ``curve`` on the same scene."""
    tour = frames_coverage(scene, tour_frames(scene, limit=budget)).curve
    frames = len(tour)
    return dict(frames=frames, coverage=float(tour[-1]), policy=float(curve[min(frames, len(curve)) - 1]),
                at={n: float(tour[min(n, frames) - 1]) for n in at})


def long_legs(records, *, longer_than: float = 5.0) -> float:
    """Share of the planned path on legs over ``longer_than`` metres: trips across the map rather than steps."""
    travel = np.array([r.travel_cost for r in records if np.isfinite(r.travel_cost)])
    return float(travel[travel > longer_than].sum() / travel.sum()) if travel.sum() > 0 else 0.0


def _frame_index(positions: np.ndarray, goal: np.ndarray) -> int:
    """The frames before the robot reached ``goal`` (the first frame within 1 cm of it; all when none)."""
    at = np.flatnonzero(np.linalg.norm(positions - goal, axis=1) < 0.01)
    return int(at[0]) if len(at) else len(positions)


def episode(args, policy: str, scene_seed: int) -> dict:
    settings = load_settings([f'sim_bridge:scene:={args.scene}', f'sim_bridge:seed:={scene_seed}',
                              f'sim_bridge:frame_budget:={args.budget}', f'policy:policy:={policy}',
                              f'policy:seed:={args.run_seed}', f'skeleton:seed:={args.run_seed}',
                              *(['profile:=reduced'] if args.reduced else []), *args.param])
    capture = Capture()
    summary = run_episode(settings, sink=capture)
    coverage = frames_coverage(summary.world, summary.poses)
    surface = summary.world.observable_surface_points(100_000)
    completeness = completeness_accuracy(summary.surfels.means.detach().cpu().numpy(), surface)[0]
    far, farthest = locality(capture.graphs)
    revisited, exploiting = revisits(summary.world, summary.poses, capture.records, capture.graphs)
    at = {n: float(coverage.curve[min(n, len(coverage.curve)) - 1]) for n in args.at}
    tour = tour_yardstick(summary.world, coverage.curve, budget=args.budget, at=args.at) if args.tour else None
    if args.save:
        args.save.mkdir(parents=True, exist_ok=True)
        np.savez(args.save / f'{policy}_{scene_seed}.npz', positions=np.array([p.position for p in summary.poses]),
                 rotations=np.array([p.rotation for p in summary.poses]), coverage=coverage.curve)
    return dict(policy=policy, seed=scene_seed, frames=summary.frames, decisions=summary.steps,
                path=summary.path_length, complete=summary.terminal, coverage=coverage.final,
                completeness=completeness, adding=coverage.adding_share(), far=far, farthest=farthest,
                revisited=revisited, exploiting=exploiting, at=at, wall=summary.wall_seconds, ending=summary.ending,
                blocked=len(capture.blocked), long=long_legs(capture.records),
                tour=tour)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--scene', default='apartment')
    parser.add_argument('--scenes', type=int, default=2, help='validation scenes (seeds from 1000000 on)')
    parser.add_argument('--first', type=int, default=0, help='index of the first validation scene')
    parser.add_argument('--budget', type=int, default=200)
    parser.add_argument('--policies', nargs='+', default=['activegs', 'nearest_frontier', 'random'])
    parser.add_argument('--run-seed', type=int, default=0)
    parser.add_argument('--reduced', action='store_true', help='the reduced profile (64x64 frames, one Adam step, '
                                                               '16x16 scoring)')
    parser.add_argument('--at', type=int, nargs='*', default=[96, 120], help='frames to report the coverage at')
    parser.add_argument('--param', action='append', default=[])
    parser.add_argument('--threads', type=int, default=2)
    parser.add_argument('--tour', action='store_true', help="beside each episode, the scripted tour of its scene")
    parser.add_argument('--save', type=Path, help="folder for each episode's camera poses and coverage curve (.npz)")
    args = parser.parse_args()
    limit_threads(args.threads)
    os.environ[HOLD_OUT_VARIABLE] = '1'  # the expert's defaults are tuned here: never on Table I's test scenes
    print(f'{len(os.sched_getaffinity(0))} cores; {args.scene} validation scenes {args.first}..'
          f'{args.first + args.scenes - 1}, budget {args.budget}, {"reduced" if args.reduced else "full"} setting, '
          f'overrides {args.param or "none"}')
    rows = []
    work = [(p, seed_for(SeedFamily.VALIDATION, args.first + i)) for i in range(args.scenes) for p in args.policies]
    for policy, seed in tqdm(work, desc='episodes', unit='episode'):
        row = episode(args, policy, seed)
        rows.append(row)
        at = ' '.join(f'@{n}: {v:.3f}' for n, v in row['at'].items())
        tqdm.write(f"{policy:>16} seed {seed}: {row['frames']} frames, {row['decisions']} decisions, "
                   f"{row['path']:.1f} m, coverage {row['coverage']:.3f} ({at}), completeness "
                   f"{row['completeness']:.3f}, frames adding {row['adding']:.2f}, candidates >3 m "
                   f"{row['far']:.2f} (farthest {row['farthest']:.1f} m), revisits {row['revisited']:.2f}, "
                   f"blocked motions {row['blocked']}, legs >5 m {row['long']:.2f} of the path, "
                   f"exploiting {row['exploiting']:.2f}, {row['wall']:.0f} s; {row['ending']}")
        if row['tour']:
            tqdm.write(f"{'':>16} {tour_line([row])}")
    for policy in args.policies:
        mine = [r for r in rows if r['policy'] == policy]
        mean = {k: mean_interval([r[k] for r in mine]) for k in ('frames', 'path', 'coverage', 'completeness',
                                                                 'adding', 'far', 'revisited', 'exploiting',
                                                                 'blocked', 'long')}
        at = ' '.join(f"@{n}: {mean_interval([r['at'][n] for r in mine]).text(3)}" for n in args.at)
        print(f"{policy:>16} mean of {len(mine)} (± 95 % interval): frames {mean['frames'].text(1)}, path "
              f"{mean['path'].text(1)} m, coverage {mean['coverage'].text(3)} ({at}), completeness "
              f"{mean['completeness'].text(3)}, frames adding {mean['adding'].text(2)}, candidates >3 m "
              f"{mean['far'].text(2)}, revisits {mean['revisited'].text(2)}, exploiting {mean['exploiting'].text(2)}, "
              f"blocked motions {mean['blocked'].text(1)}, legs >5 m {mean['long'].text(2)} of the path, "
              f"completed {sum(r['complete'] for r in mine)}")
        if args.tour:
            print(f"{'':>16} {tour_line(mine)}")


def tour_line(rows: list[dict]) -> str:
    """The tour beside the policy, averaged over ``rows``: coverage after the tour's frames and at each checkpoint."""
    tour = [r['tour'] for r in rows]
    mean = {k: np.mean([t[k] for t in tour]) for k in ('frames', 'coverage', 'policy')}
    at = ' '.join(f"@{n}: {np.mean([t['at'][n] for t in tour]):.3f} (policy/tour "
                  f"{np.mean([r['at'][n] for r in rows]) / max(np.mean([t['at'][n] for t in tour]), 1e-9):.2f})"
                  for n in tour[0]['at'])
    return (f"scripted tour: {mean['frames']:.0f} frames, coverage {mean['coverage']:.3f}; the policy after as many "
            f"{mean['policy']:.3f} (policy/tour {mean['policy'] / max(mean['coverage'], 1e-9):.2f}); tour {at}")


if __name__ == '__main__':
    main()
