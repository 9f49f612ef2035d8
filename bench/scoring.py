"""Viewpoint scoring time for 100 candidates on a map of a scripted tour (the planning path).

Maps the first ``--frames`` frames of the apartment tour (voxels and surfels, CPU
defaults), then scores ``--candidates`` random camera poses in the known free space,
as the skeleton's candidate generation would, and reports the time split into the
voxel ray marching and the batched surfel renders, for the PyTorch reference
rasteriser and (on the CPU) the native one side by side.

    source scripts/env.sh && python bench/scoring.py
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch
from scipy.spatial.transform import Rotation
from tqdm import tqdm

from asr_common.geometry import Pose
from asr_common.map_layout import VoxelState
from asr_mapping import scoring
from asr_mapping.clouds import map_clouds
from asr_mapping.rasterizer import Backend
from asr_mapping.surfel_map import MapConfig, SurfelMap
from asr_mapping.voxels import VoxelMap
from asr_sim_bridge.sim.builtin_scenes import builtin_scene
from asr_sim_bridge.sim.camera import RgbdCamera, sim_camera
from asr_sim_bridge.sim.tour import tour_frames


def timed(function, repeats: int) -> tuple[float, object]:
    times, result = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        result = function()
        times.append(time.perf_counter() - start)
    return float(np.median(times)), result


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--frames', type=int, default=30)
    parser.add_argument('--candidates', type=int, default=100)
    parser.add_argument('--repeats', type=int, default=5)
    parser.add_argument('--width', type=int, default=32, help='scoring image size (ActiveGS: 128)')
    parser.add_argument('--device', default='cuda' if torch.cuda.is_available() else 'cpu')
    args = parser.parse_args()
    scene = builtin_scene('apartment', 0)
    poses = tour_frames(scene, limit=args.frames)
    model = sim_camera()
    k = model.intrinsics
    intrinsics = k
    camera, voxels, surfel_map = RgbdCamera(scene, model), VoxelMap(), SurfelMap(MapConfig(), device=args.device)
    for pose in tqdm(poses, desc='mapping', unit='frame'):
        frame = camera.render(pose)
        voxels.integrate(frame.depth, intrinsics, pose.rotation, pose.position)
        surfel_map.add_frame(frame.rgb, frame.depth, intrinsics, pose.rotation, pose.position)
    surfels = surfel_map.surfels()
    rois = map_clouds(voxels, surfels).rois
    rng = np.random.default_rng(0)
    free = voxels.centres(np.argwhere(voxels.states() == VoxelState.FREE))
    picks = free[rng.integers(0, len(free), args.candidates)]
    rotations = Rotation.random(args.candidates, random_state=rng).as_matrix()
    candidates = [Pose(r, p) for r, p in zip(rotations, picks)]
    config = scoring.ScoringConfig(width=args.width, height=args.width, batch=args.candidates)
    print(f'map of {len(poses)} frames: {voxels.shape} voxels, {len(surfels.means)} surfels, {len(rois.kinds)} ROIs; '
          f'{args.candidates} candidates at {args.width}x{args.width} on {args.device}, '
          f'{torch.get_num_threads()} threads, median of {args.repeats}')
    grid = scoring._grid(voxels, rois)
    directions = scoring._ray_directions(scoring.training_camera(intrinsics, (args.width, args.width),
                                                                 np.eye(3), np.zeros(3)))
    cameras = [scoring.training_camera(intrinsics, (args.width, args.width), c.rotation, c.position,
                                       device=args.device) for c in candidates]
    backends = [Backend.REFERENCE] + ([Backend.NATIVE] if args.device == 'cpu' else [])
    totals = {}
    for backend in backends:
        chosen = config._replace(backend=backend)
        totals[backend], scores = timed(lambda: scoring.score_viewpoints(
            voxels, surfels, rois, candidates, intrinsics=intrinsics, config=chosen), args.repeats)
        renders, (_, surface) = timed(lambda: scoring._render_scores(surfels, cameras, config.depth_max,
                                                                      backend=backend), args.repeats)
        rays, _ = timed(lambda: scoring._ray_scores(voxels, grid, rois, candidates, directions, surface, chosen),
                        args.repeats)
        print(f'{backend.value:>9}: scoring {totals[backend]:.3f} s ({1000 * totals[backend] / args.candidates:.1f} ms '
              f'a candidate): surfel renders {renders:.3f} s, voxel ray marching {rays:.3f} s')
    if len(totals) == 2:
        print(f'native is {totals[Backend.REFERENCE] / totals[Backend.NATIVE]:.1f}x faster than the reference')
    print(f'candidates seeing a frontier: {(scores.visible_frontiers > 0).mean():.2f}, '
          f'seeing an ROI: {np.mean([len(r) > 0 for r in scores.roi_ids]):.2f}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
