"""Novel views rank a map of what the camera saw above the blank map."""

from __future__ import annotations

import numpy as np

from asr_common.geometry import camera_pose
from asr_experiments.novel_views import blank_surfels, evaluate, evaluate_maps
from asr_mapping.surfel_map import MapConfig, SurfelMap
from asr_sim_bridge.sim.builtin_scenes import builtin_scene
from asr_sim_bridge.sim.camera import RgbdCamera, sim_camera


def test_evaluation_ranks_a_map_above_the_blank_map() -> None:
    scene = builtin_scene('two_room', 0)
    model = sim_camera(width=96, height=96)
    k = model.intrinsics
    camera = RgbdCamera(scene, model)
    surfel_map = SurfelMap(MapConfig(iterations=2))
    start = scene.start_pose.position
    poses = [camera_pose(start, yaw=yaw) for yaw in np.linspace(0, 2 * np.pi, 6, endpoint=False)]
    for pose in poses:
        frame = camera.render(pose)
        surfel_map.add_frame(frame.rgb, frame.depth, k, pose.rotation, pose.position)
    views = [camera_pose(start + [0.3, 0.2, 0.0], yaw=yaw, pitch=0.2) for yaw in (0.5, 2.5, 4.5)]
    mapped = evaluate(surfel_map.surfels(), scene, views, width=128, height=128, surface_points=20_000)
    blank = evaluate(blank_surfels(), scene, views, width=128, height=128, surface_points=20_000)
    assert mapped.psnr > blank.psnr + 5 and mapped.ssim > blank.ssim
    assert mapped.depth_mae < 0.5 * blank.depth_mae
    assert mapped.completeness > 0.05 and blank.completeness == 0.0  # one spot sees a small share of the surface
    assert mapped.accuracy > 0.9
    assert mapped.lpips is None  # never computed without backbone weights


def test_maps_scored_together_score_as_alone() -> None:
    """Several maps share the true images of the views; each scores as it would alone."""
    scene = builtin_scene('two_room', 0)
    model = sim_camera(width=64, height=64)
    surfel_map = SurfelMap(MapConfig(iterations=1))
    frame = RgbdCamera(scene, model).render(scene.start_pose)
    surfel_map.add_frame(frame.rgb, frame.depth, model.intrinsics, scene.start_pose.rotation, scene.start_pose.position)
    views = [camera_pose(scene.start_pose.position + [0.2, 0.1, 0.0], yaw=yaw) for yaw in (0.2, 3.0)]
    options = dict(width=80, height=80, surface_points=5_000)
    together = evaluate_maps({'map': surfel_map.surfels(), 'blank': blank_surfels()}, scene, views, **options)
    assert together == {'map': evaluate(surfel_map.surfels(), scene, views, **options),
                        'blank': evaluate(blank_surfels(), scene, views, **options)}
    assert together['map'].psnr > together['blank'].psnr
