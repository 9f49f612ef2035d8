"""Offline refinement of a recorded episode's map (no rclpy): its frames from the bag, more Adam steps, metrics.

The frames are paired from the bag's colour, depth, camera info and camera pose exactly
as the mapping node pairs them (``FrameAssembler``); every ``holdout``-th frame is kept
out of the optimisation, so that the photometric PSNR and depth error on those frames
say how the map does on views it was not fitted to (on any bag, real robot or simulated).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

import numpy as np
import torch
from rosbags.highlevel import AnyReader
from rosbags.highlevel.anyreader import AnyReaderError

from asr_common import names
from asr_common.errors import BagError
from asr_mapping.frames import Frame, FrameAssembler, FrameError
from asr_mapping.mapping_core import part_value
from asr_mapping.metrics import psnr
from asr_mapping.rasterizer import Surfels
from asr_mapping.surfel_map import Keyframe, MapConfig, SurfelMap

# 3DGS's learning rates (positions scaled to surfels of a few centimetres): refinement runs
# long enough for them, where online mapping's few steps per frame keep colour nearly fixed.
_END_NS = 10**15  # arrival time after which a bag's incomplete frames are dropped
REFINE_RATES = dict(lr_means=1e-4, lr_rotations=1e-3, lr_scales=5e-3, lr_colours=2.5e-3, lr_opacities=2.5e-2)


class FrameTopics(NamedTuple):
    """The bag's topics of what a frame is made of (the recorder's names by default)."""

    colour: str = '/' + names.COLOUR
    depth: str = '/' + names.DEPTH
    info: str = '/' + names.COLOUR_INFO
    pose: str = '/' + names.CAMERA_POSE


class RecordedFrames(NamedTuple):
    """The frames a bag holds, and why the others were dropped."""

    frames: list[Frame]
    dropped: list[str]


class FrameScores(NamedTuple):
    """How a map renders some recorded frames: colour PSNR over their valid-depth pixels, depth MAE."""

    frames: int
    psnr: float
    depth_mae: float


def read_frames(bag: Path | str, *, topics: FrameTopics = FrameTopics(), max_pose_age: float = 0.05,
                sync_slop: float = 0.01) -> RecordedFrames:
    """Every frame of ``bag``, paired by stamp; raises BagError if it cannot be read or lacks a topic."""
    kinds = dict(zip(topics._fields, topics))
    # A bag is read at once: every part waits until the end, and then what is incomplete is dropped.
    assembler = FrameAssembler(max_pose_age_ns=int(max_pose_age * 1e9), slop_ns=int(sync_slop * 1e9), hold_ns=_END_NS)
    frames, dropped = [], []

    def take(results: list[Frame | FrameError]) -> None:
        for result in results:
            (dropped.append(str(result)) if isinstance(result, FrameError) else frames.append(result))

    if not Path(bag).is_dir():
        raise BagError(f"Cannot read bag '{bag}': it is not a bag folder.")
    try:
        with AnyReader([Path(bag)]) as reader:
            present = {c.topic for c in reader.connections}
            missing = [topic for topic in topics if topic not in present]
            if missing:
                raise BagError(f"Bag '{bag}' has no {', '.join(missing)} topic, which a frame needs.")
            wanted = [c for c in reader.connections if c.topic in topics]
            by_topic = {topic: kind for kind, topic in kinds.items()}
            for connection, _, raw in reader.messages(connections=wanted):
                msg = reader.deserialize(raw, connection.msgtype)
                stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
                try:
                    value = part_value(by_topic[connection.topic], msg)
                except ValueError as exc:
                    dropped.append(f'a camera pose at {stamp} ns is not a pose ({exc})')
                    continue
                take(assembler.add(by_topic[connection.topic], stamp, value, now_ns=0))
            take(assembler.expire(now_ns=2 * _END_NS))
    except (AnyReaderError, OSError) as exc:
        raise BagError(f"Cannot read bag '{bag}': {exc}.") from None
    frames.sort(key=lambda f: f.stamp_ns)
    return RecordedFrames(frames, dropped)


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

