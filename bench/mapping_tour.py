"""Mapping time per frame and map quality after a scripted tour (aims: 25 dB PSNR, 0.05 m depth MAE, 0.9 completeness).

Renders the first ``--frames`` frames of the scripted tour of a built-in scene,
feeds them to the surfel map at its default (CPU) settings, then evaluates the map
and a blank map on test views sampled in free space away from the trajectory. Also
prints the completeness of the frames' own depth points (at 128x128), the most any
map made from these frames could reach.

    source scripts/env.sh && python bench/mapping_tour.py --scene apartment --frames 60 [--idle-steps 5]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch
from tqdm import tqdm

from asr_experiments.coverage import frames_coverage
from asr_experiments.map_quality import sample_test_views
from asr_experiments.novel_views import blank_surfels, evaluate_maps
from asr_mapping.clouds import map_clouds
from asr_mapping.surfel_map import MapConfig, SurfelMap
from asr_mapping.voxels import VoxelMap
from asr_sim_bridge.sim.builtin_scenes import builtin_scene
from asr_sim_bridge.sim.camera import RgbdCamera, sim_camera
from asr_sim_bridge.sim.tour import tour_frames


def map_config(settings: list[str]) -> MapConfig:
    """MapConfig with FIELD=VALUE overrides, each converted to its field's type."""
    defaults = MapConfig()
    changes = {}
    for setting in settings:
        name, _, value = setting.partition('=')
        if name not in MapConfig._fields or not value:
            raise ValueError(f'{setting!r} is not FIELD=VALUE with a MapConfig field ({", ".join(MapConfig._fields)})')
        changes[name] = type(getattr(defaults, name))(value)
    return defaults._replace(**changes)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--scene', default='apartment')
    parser.add_argument('--frames', type=int, default=60)
    parser.add_argument('--views', type=int, default=100, help='test views for the image metrics')
    parser.add_argument('--device', default='cuda' if torch.cuda.is_available() else 'cpu')
    parser.add_argument('--set', action='append', default=[], metavar='FIELD=VALUE',
                        help='a MapConfig field other than its default, e.g. train_width=128 iterations=10 '
                             '(repeatable); backend=reference maps with the PyTorch rasteriser')
    parser.add_argument('--idle-steps', type=int, default=0,
                        help="refinement steps on past keyframes after each frame: the mapping node's idle_steps when "
                             'the robot leaves it time for all of them')
    parser.add_argument('--eval-size', type=int, default=0, help="test view size (default: the frames' 512)")
    args = parser.parse_args()
    try:
        config = map_config(args.set)
    except ValueError as error:
        parser.error(str(error))
    if args.idle_steps < 0:
        parser.error(f'--idle-steps must be 0 or more, not {args.idle_steps}')
    scene = builtin_scene(args.scene, 0)
    poses = tour_frames(scene, limit=args.frames)
    model = sim_camera()
    k = model.intrinsics
    camera = RgbdCamera(scene, model)
    surfel_map = SurfelMap(config, device=args.device)
    voxels = VoxelMap()
    parts = []  # per frame: voxel integration, surfel map, map clouds (what the node does per frame)
    for pose in tqdm(poses, desc='mapping', unit='frame'):
        frame = camera.render(pose)
        start = time.perf_counter()
        voxels.integrate(frame.depth, k, pose.rotation, pose.position)
        integrated = time.perf_counter()
        surfel_map.add_frame(frame.rgb, frame.depth, k, pose.rotation, pose.position)
        if args.idle_steps:
            surfel_map.refine(args.idle_steps)
        mapped_at = time.perf_counter()
        map_clouds(voxels, surfel_map.surfels())
        parts.append((integrated - start, mapped_at - integrated, time.perf_counter() - mapped_at))
    parts = np.array(parts)
    times = parts.sum(1)
    bound = frames_coverage(scene, poses).final
    views = sample_test_views(scene.free_space, args.views, seed=7, trajectory=np.array([p.position for p in poses]))
    size = dict(width=args.eval_size or k.width, height=args.eval_size or k.height)
    scored = evaluate_maps({'map': surfel_map.surfels(), 'blank map': blank_surfels()}, scene, views, **size)
    print(f'{args.scene}: {len(poses)} frames of {k.width}x{k.height}, '
          f'mapped at {config.train_width}x{config.train_height}, {config.iterations} Adam steps, '
          f'{config.history} history frames, {args.idle_steps} idle steps, {config.backend.value} rasteriser, '
          f'on {args.device}: '
          f'{len(surfel_map)} surfels; test views at {size["width"]}x{size["height"]}')
    print(f'mapping time per frame: median {np.median(times):.2f} s, mean {np.mean(times):.2f} s '
          f'({1 / np.mean(times):.2f} frames/s against the aim of 1); first 10 frames {np.mean(times[:10]):.2f} s, '
          f'last 10 {np.mean(times[-10:]):.2f} s')
    voxel_s, surfel_s, cloud_s = parts.mean(0)
    print(f'  of which voxel integration {voxel_s:.3f} s, surfel map {surfel_s:.3f} s, '
          f'map clouds and ROIs {cloud_s:.3f} s')
    print(f"completeness of the frames' own depth points: {bound:.3f} (the most a map of these frames can reach)")
    for name, m in scored.items():
        print(f'{name:>9}: PSNR {m.psnr:5.2f} dB  SSIM {m.ssim:.3f}  depth MAE {m.depth_mae:.3f} m  '
              f'completeness {m.completeness:.3f}  accuracy {m.accuracy:.3f}  (LPIPS: no backbone weights given)')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
