"""Offline refinement of a recorded episode's map (no rclpy): its frames from the bag, more Adam steps, metrics.

The frames are paired from the bag's colour, depth, camera info and camera pose exactly
as the mapping node pairs them (``asr_common.bag.frames``); every ``holdout``-th frame is kept
out of the optimisation, so that the photometric PSNR and depth error on those frames
say how the map does on views it was not fitted to (on any bag, real robot or simulated).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np
import torch

from asr_common.rgbd_frames import Frame
from asr_mapping.metrics import psnr
from asr_mapping.rasterizer import Surfels
from asr_mapping.surfel_map import Keyframe, MapConfig, SurfelMap

# 3DGS's learning rates (positions scaled to surfels of a few centimetres): refinement runs
# long enough for them, where online mapping's few steps per frame keep colour nearly fixed.
REFINE_RATES = dict(lr_means=1e-4, lr_rotations=1e-3, lr_scales=5e-3, lr_colours=2.5e-3, lr_opacities=2.5e-2)


class FrameScores(NamedTuple):
    """How a map renders some recorded frames: colour PSNR over their valid-depth pixels, depth MAE."""

    frames: int
    psnr: float
    depth_mae: float


def refinement_map(surfels: Surfels, frames: list[Frame], *, size: tuple[int, int], holdout: int, seed: int = 0,
                   device: str | torch.device = 'cpu') -> tuple[SurfelMap, list[Keyframe]]:
    """A map of ``surfels`` holding the training frames at ``size``, and the held-out frames (every ``holdout``-th)."""
    config = MapConfig(train_width=size[0], train_height=size[1], seed=seed, **REFINE_RATES)
    surfel_map = SurfelMap.from_surfels(surfels, config, device=device)
    held_out = []
    for k, frame in enumerate(frames):
        if holdout and k % holdout == holdout - 1:
            held_out.append(surfel_map.keyframe(frame.rgb, frame.depth, frame.intrinsics, frame.rotation,
                                                 frame.position))
        else:
            surfel_map.add_keyframe(frame.rgb, frame.depth, frame.intrinsics, frame.rotation, frame.position)
    return surfel_map, held_out


def score_frames(surfel_map: SurfelMap, frames: list[Keyframe], *,
                 progress: Callable[[], None] = lambda: None) -> FrameScores:
    """Colour PSNR and depth MAE of the map's renders of ``frames``, over pixels with valid depth."""
    psnrs, depth_errors = [], []
    with torch.no_grad():
        for frame in frames:
            render = surfel_map.render(frame.camera)
            valid = (frame.depth > 0).cpu().numpy()
            rendered_depth = (render.depth / render.opacity.clamp(min=1e-6)).cpu().numpy()
            psnrs.append(psnr(render.colour.cpu().numpy()[valid], frame.rgb.cpu().numpy()[valid]))
            depth_errors.append(float(np.abs(rendered_depth - frame.depth.cpu().numpy())[valid].mean()))
            progress()
    if not frames:
        return FrameScores(0, float('nan'), float('nan'))
    return FrameScores(len(frames), float(np.mean(psnrs)), float(np.mean(depth_errors)))

