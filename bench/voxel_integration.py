"""Voxel integration time per 512x512 depth frame (aim: 20 ms or less on 2 cores).

Renders the scripted tour of a built-in scene with the simulated camera, then times
VoxelMap.integrate on each frame at the default 0.3 m resolution.

    source scripts/env.sh && python bench/voxel_integration.py --scene apartment
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from asr_common.map_layout import VoxelState
from asr_mapping.voxels import VoxelMap
from asr_sim_bridge.sim.builtin_scenes import builtin_scene
from asr_sim_bridge.sim.camera import RgbdCamera, sim_camera
from asr_sim_bridge.sim.tour import tour_frames

AIM_MS = 20.0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--scene', default='apartment')
    parser.add_argument('--resolution', type=float, default=0.3)
    parser.add_argument('--ray-stride', type=int, default=8)
    args = parser.parse_args()
    scene = builtin_scene(args.scene, 0)
    poses = tour_frames(scene)
    model = sim_camera()
    camera = RgbdCamera(scene, model)
    frames = [camera.render(p).depth for p in poses]
    k = model.intrinsics
    grid = VoxelMap(resolution=args.resolution)
    times = []
    for pose, depth in zip(poses, frames):
        start = time.perf_counter()
        grid.integrate(depth, k, pose.rotation, pose.position, ray_stride=args.ray_stride)
        times.append(1000 * (time.perf_counter() - start))
    states = grid.states()
    ms = np.array(times)
    print(f'{args.scene}: {len(frames)} frames of {k.width}x{k.height}, {args.resolution} m voxels, '
          f'ray stride {args.ray_stride}')
    print(f'integration per frame: median {np.median(ms):.1f} ms, mean {ms.mean():.1f} ms, max {ms.max():.1f} ms '
          f'({AIM_MS / np.median(ms):.2f}x the {AIM_MS:.0f} ms aim)')
    print(f'grid {grid.shape}: {int((states == VoxelState.FREE).sum())} free, '
          f'{int((states == VoxelState.OCCUPIED).sum())} occupied, {len(grid.frontiers())} frontier voxels')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
