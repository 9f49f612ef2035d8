"""The bridge's frames through a lens: distorted as a driver sends them, or the lens's field alone."""

from __future__ import annotations

import numpy as np

from asr_common.geometry import camera_pose
from asr_common.images import decode_colour, decode_depth, image_fields
from asr_common.lens import field, lens_from
from asr_common.ros_convert import stamp_at
from asr_sim_bridge.frame_messages import Frames, frame_messages
from asr_sim_bridge.sim.camera import RgbdFrame, sim_camera

LENS = lens_from(model='rational_polynomial', d=[0.58, -2.65, 0.0006, -0.0003, 1.53, 0.46, -2.48, 1.46])
MODEL = sim_camera(width=64, height=48)


def messages(frames: Frames) -> dict[str, object]:
    rng = np.random.default_rng(0)
    frame = RgbdFrame(rng.integers(0, 255, (48, 64, 3)).astype(np.uint8), np.full((48, 64), 2.0, np.float32))
    return frame_messages(frame, pose=camera_pose(np.zeros(3), yaw=0.0), velocity=np.zeros(3), stamp=stamp_at(1.0),
                          model=MODEL, frames=frames)


def test_the_lens_field_alone_blanks_depth_outside_it_and_leaves_the_rest_undistorted() -> None:
    plain, distorted = messages(Frames()), messages(Frames(lens=LENS))
    only = messages(Frames(lens=LENS, lens_field_only=True))
    colour, depth = (decode_colour(image_fields(only['colour'])), decode_depth(image_fields(only['depth'])))
    seen = field(MODEL.intrinsics, LENS)
    assert 0.05 < 1 - seen.mean() < 0.5
    assert np.array_equal(colour, decode_colour(image_fields(plain['colour'])))
    assert np.array_equal(depth > 0, seen) and np.allclose(depth[seen], 2.0)
    assert not any(only['colour_info'].d) and any(distorted['colour_info'].d)
    assert not np.array_equal(decode_colour(image_fields(distorted['colour'])), colour)
