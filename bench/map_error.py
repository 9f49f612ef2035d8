"""Where a map's image error lies on its test views: in what it shows, or in what it never saw.

Scores a saved map (the main job's, say) on the scene's test views at the frames' size, as
asr_map_metrics does, and splits each view's pixels into those the map covers (opacity at least 0.5)
and those it leaves empty. It prints the share of the squared colour error in each, the PSNR over the
covered pixels alone (what better training could reach without more exploration), and how much of
each test view sees a surface within the sensor's depth range (0.3 to 4 m): views that see mostly
nothing in range would judge what no robot could map.

    source scripts/env.sh && python bench/map_error.py bags/explore_X_map/map.ply --bag bags/explore_X
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import open3d as o3d
import torch
from tqdm import tqdm

from asr_experiments.episode import read_episode
from asr_experiments.map_quality import sample_test_views
from asr_experiments.novel_views import TrueViews
from asr_mapping.ply import read_ply
from asr_mapping.rasterizer import Camera, rasterize
from asr_sim_bridge.sim.camera import pixel_rays, sim_camera
from asr_sim_bridge.sim.world import load_scene


def in_range_share(mesh, pose, *, near: float = 0.3, far: float = 4.0, grid: int = 32) -> float:
    """The share of a view's rays (a grid x grid sample of the 60x60 degree camera) hitting within near..far."""
    rays = pixel_rays(sim_camera(width=grid, height=grid).intrinsics) @ pose.rotation.T.astype(np.float32)
    origins = np.broadcast_to(pose.position.astype(np.float32), rays.shape)
    depth = mesh.cast_rays(o3d.core.Tensor(np.hstack([origins, rays])))['t_hit'].numpy()
    return float(((depth >= near) & (depth <= far)).mean())


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('map', type=Path)
    parser.add_argument('--bag', type=Path, required=True)
    parser.add_argument('--views', type=int, default=100)
    parser.add_argument('--size', type=int, default=0, help="test view size (default: the frames' height)")
    args = parser.parse_args()
    episode = read_episode(args.bag)
    scene = load_scene(episode.scene, seed=episode.seed)
    side = args.size or episode.frame_size[1]
    surfels = read_ply(args.map)
    views = sample_test_views(scene.free_space, args.views, seed=7, trajectory=episode.positions)
    model = sim_camera(width=side, height=side)
    truth_camera = TrueViews(scene, width=side, height=side)
    k = model.intrinsics
    covered_error, empty_error, covered_pixels, shares = 0.0, 0.0, 0, []
    mesh = scene.raycasting_scene()
    for pose in tqdm(views, desc='test views', unit='view'):
        truth = truth_camera.render(pose).rgb.astype(np.float64) / 255.0
        camera = Camera(side, side, k.fx, k.fy, k.cx, k.cy, torch.as_tensor(pose.rotation, dtype=torch.float32),
                        torch.as_tensor(pose.position, dtype=torch.float32))
        with torch.no_grad():
            render = rasterize(surfels, camera)
        covered = render.opacity.numpy() >= 0.5
        error = ((render.colour.numpy() - truth) ** 2).sum(-1)
        covered_error += error[covered].sum()
        empty_error += error[~covered].sum()
        covered_pixels += int(covered.sum())
        shares.append(in_range_share(mesh, pose))
    pixels = len(views) * side * side
    total = covered_error + empty_error
    print(f"'{args.map}' on {len(views)} test views at {side}x{side} ({episode.scene}, seed {episode.seed}):")
    print(f'  pixels the map covers: {covered_pixels / pixels:.3f}; their share of the squared error: '
          f'{covered_error / total:.3f}, the empty pixels\' {empty_error / total:.3f}')
    print(f'  PSNR over all pixels {10 * np.log10(3 * pixels / total):.2f} dB (pooled), over the covered ones '
          f'{10 * np.log10(3 * covered_pixels / covered_error):.2f} dB')
    shares = np.array(shares)
    print(f'  share of each view in the sensor\'s range (0.3-4 m): min {shares.min():.2f}, 5th percentile '
          f'{np.percentile(shares, 5):.2f}, median {np.median(shares):.2f}; views under half: {(shares < 0.5).sum()}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
