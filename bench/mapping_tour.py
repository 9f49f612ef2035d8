"""Mapping time per frame and map quality after a scripted tour (aims: 25 dB PSNR, 0.05 m depth MAE, 0.9 completeness).

Renders the first ``--frames`` frames of the scripted tour of a built-in scene,
feeds them to the surfel map at its default (CPU) settings, then evaluates the map
and a blank map on test views sampled in free space away from the trajectory.

    source scripts/env.sh && python bench/mapping_tour.py --scene apartment --frames 60
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch
from tqdm import tqdm

from asr_mapping.evaluation import blank_surfels, evaluate
from asr_mapping.metrics import sample_test_views
from asr_mapping.surfel_map import MapConfig, SurfelMap
from asr_sim_bridge.sim.builtin_scenes import builtin_scene
from asr_sim_bridge.sim.camera import RgbdCamera, sim_camera
from asr_sim_bridge.sim.episode import SimRobot
from asr_sim_bridge.sim.robot import SIM_MOTION, CollisionChecker, Mode
from asr_sim_bridge.sim.tour import scripted_tour


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--scene', default='apartment')
    parser.add_argument('--frames', type=int, default=60)
    parser.add_argument('--views', type=int, default=30, help='test views for the image metrics')
    parser.add_argument('--device', default='cuda' if torch.cuda.is_available() else 'cpu')
    args = parser.parse_args()
    scene = builtin_scene(args.scene, 0)
    robot = SimRobot(CollisionChecker(scene), profile=SIM_MOTION, mode=Mode.FREE_FLYING, frame_budget=1000)
    poses = ([scene.start_pose] + [s.pose for s in robot.follow(scripted_tour(scene)).steps])[: args.frames]
    model = sim_camera()
    k = model.intrinsics
    camera = RgbdCamera(scene, model)
    config = MapConfig()
    surfel_map = SurfelMap(config, device=args.device)
    times = []
    for pose in tqdm(poses, desc='mapping', unit='frame'):
        frame = camera.render(pose)
        start = time.perf_counter()
        surfel_map.add_frame(frame.rgb, frame.depth, (k.fx, k.fy, k.cx, k.cy), pose.rotation, pose.position)
        times.append(time.perf_counter() - start)
    views = sample_test_views(scene.free_space, args.views, seed=7, trajectory=np.array([p.position for p in poses]))
    size = dict(width=config.train_width, height=config.train_height)
    mapped = evaluate(surfel_map.surfels(), scene, views, **size)
    blank = evaluate(blank_surfels(), scene, views, **size)
    print(f'{args.scene}: {len(poses)} frames of {k.width}x{k.height}, mapped at {config.train_width}x{config.train_height} '
          f'on {args.device}: {len(surfel_map)} surfels')
    print(f'mapping time per frame: median {np.median(times):.2f} s, mean {np.mean(times):.2f} s '
          f'({1 / np.median(times):.2f} frames/s against the aim of 1)')
    for name, m in (('map', mapped), ('blank map', blank)):
        print(f'{name:>9}: PSNR {m.psnr:5.2f} dB  SSIM {m.ssim:.3f}  depth MAE {m.depth_mae:.3f} m  '
              f'completeness {m.completeness:.3f}  accuracy {m.accuracy:.3f}  (LPIPS: no backbone weights given)')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
