"""The surfel map on rendered frames of a built-in scene: it explains what it has seen."""

from __future__ import annotations

import cv2
import numpy as np
import torch

from asr_common.geometry import camera_pose, pinhole
from asr_common.lens import lens_from, rectify
from asr_mapping.rasterizer import quaternion_matrices
from asr_mapping.surfel_map import (
    MapConfig,
    SurfelMap,
    quaternions_from_normals,
    training_camera,
)
from asr_sim_bridge.sim.builtin_scenes import builtin_scene
from asr_sim_bridge.sim.camera import RgbdCamera, sim_camera


def test_normals_become_the_surfel_axis() -> None:
    normals = torch.nn.functional.normalize(torch.tensor([[0.0, 0, 1], [0, 0, -1], [1, 0, 0], [0.3, -0.4, 0.5]]), dim=1)
    axes = quaternion_matrices(quaternions_from_normals(normals))[:, :, 2]
    assert torch.allclose(axes, normals, atol=1e-6)


def test_three_frames_are_explained_far_better_than_by_a_blank_map() -> None:
    scene = builtin_scene('two_room', 0)
    model = sim_camera(width=128, height=128)
    k = model.intrinsics
    camera = RgbdCamera(scene, model)
    start = scene.start_pose.position
    poses = [camera_pose(start, yaw=yaw) for yaw in (0.0, 0.3, 0.6)]
    surfel_map = SurfelMap(MapConfig(iterations=3, seed=1))
    for pose in poses:
        frame = camera.render(pose)
        stats = surfel_map.add_frame(frame.rgb, frame.depth, k, pose.rotation, pose.position)
    assert stats.surfels > 1000
    assert float(surfel_map.surfels().confidences.max()) > 0  # seen surfels gained confidence
    pose = camera_pose(start, yaw=0.45)  # between the mapped views
    frame = camera.render(pose)
    cam = training_camera(k, (64, 64), pose.rotation, pose.position)
    truth = torch.as_tensor(cv2.resize(frame.rgb, (64, 64), interpolation=cv2.INTER_AREA)).float() / 255
    depth = torch.as_tensor(cv2.resize(frame.depth, (64, 64), interpolation=cv2.INTER_NEAREST))
    with torch.no_grad():
        render = surfel_map.render(cam)
    psnr = float(10 * torch.log10(1 / ((render.colour - truth) ** 2).mean()))
    blank = float(10 * torch.log10(1 / (truth ** 2).mean()))
    assert psnr > blank + 8.0
    valid = (depth > 0) & (render.opacity > 0.5)
    assert valid.float().mean() > 0.8
    mae = float((render.depth[valid] / render.opacity[valid] - depth[valid]).abs().mean())
    assert mae < 0.1
    assert np.isfinite(psnr)


def test_training_colours_at_the_lens_edge_are_the_seen_colours_not_darkened() -> None:
    """Where the lens saw nothing depth is 0; colours averaged across that edge must not mix in black."""
    lens = lens_from(model='rational_polynomial', d=[0.58, -2.65, 0.0006, -0.0003, 1.53, 0.46, -2.48, 1.46])
    k = pinhole(width=64, height=48, hfov_deg=65.0, vfov_deg=51.0)
    rgb = rectify(np.full((48, 64, 3), 200, np.uint8), k, lens, nearest=False)
    depth = rectify(np.full((48, 64), 2.0, np.float32), k, lens, nearest=True)
    assert 0.05 < np.mean(depth == 0) < 0.5  # the corners the lens does not see
    keyframe = SurfelMap(MapConfig(train_width=16, train_height=12)).keyframe(rgb, depth, k, np.eye(3), np.zeros(3))
    seen = keyframe.depth.numpy() > 0
    np.testing.assert_allclose(keyframe.rgb.numpy()[seen], 200 / 255, atol=1 / 255)
