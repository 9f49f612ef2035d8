"""RGB-D render rate of the simulated camera (Open3D ray casting + texture lookup), frames per second.

Renders the poses of the scripted tour of each scene and reports mean time per
frame split into Open3D's ray cast and the rest, for the sim profile (512x512) and the
Azure Kinect 720P profile, with the ratio to the 30 frames/s aim. The cast is timed as the
camera runs it (Open3D's threads wake for each frame) and, for comparison, back to back.

    source scripts/env.sh && python bench/render_rate.py
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import open3d as o3d

from asr_sim_bridge.sim.builtin_scenes import builtin_scene
from asr_sim_bridge.sim.camera import RgbdCamera, azure_kinect_720p, sim_camera
from asr_sim_bridge.sim.tour import scripted_tour

AIM_FPS = 30.0


def time_profile(scene, model, poses) -> tuple[float, float, float]:
    """Mean seconds a frame: the whole render, its ray cast, and the same casts back to back."""
    camera = RgbdCamera(scene, model)
    camera.render(poses[0])  # warm-up
    casts = []
    start = time.perf_counter()
    for pose in poses:
        camera.render(pose)
        casts.append(camera.cast_seconds)
    total = (time.perf_counter() - start) / len(poses)
    raycaster = scene.raycasting_scene()
    rays = []
    for pose in poses:
        d = camera._rays @ pose.rotation.T.astype(np.float32)
        rays.append(o3d.core.Tensor(np.hstack([np.broadcast_to(pose.position.astype(np.float32), d.shape), d])))
    start = time.perf_counter()
    for r in rays:
        raycaster.cast_rays(r)
    return total, float(np.mean(casts)), (time.perf_counter() - start) / len(poses)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--scenes', nargs='+', default=['two_room', 'apartment', 'two_storey'])
    parser.add_argument('--frames', type=int, default=40, help='tour poses rendered per scene')
    args = parser.parse_args()
    print(f'{"scene":<12} {"profile":<22} {"triangles":>9} {"ms/frame":>9} {"cast ms":>8} '
          f'{"back to back":>12} {"frames/s":>9} {"vs 30/s":>8}')
    for name in args.scenes:
        scene = builtin_scene(name, 0)
        poses = scripted_tour(scene)[: args.frames]
        for model in (sim_camera(), azure_kinect_720p()):
            total, cast, back_to_back = time_profile(scene, model, poses)
            print(f'{name:<12} '
                  f'{model.name + " " + str(model.intrinsics.width) + "x" + str(model.intrinsics.height):<22} '
                  f'{len(scene.mesh.triangles):>9} {1000 * total:>9.1f} {1000 * cast:>8.1f} '
                  f'{1000 * back_to_back:>12.1f} {1 / total:>9.1f} {1 / total / AIM_FPS:>8.2f}', flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
