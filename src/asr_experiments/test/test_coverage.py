"""Frames' coverage: what the frames' own depth points reach of the observable surface."""

from __future__ import annotations

import numpy as np
import open3d as o3d
import pytest

from asr_common.geometry import camera_pose, yaw_pitch
from asr_experiments.coverage import Coverage, depth_points, frames_coverage, path_to_share
from asr_sim_bridge.sim.builtin_scenes import builtin_scene
from asr_sim_bridge.sim.camera import RgbdCamera, sim_camera


@pytest.fixture(scope='module')
def scene():
    return builtin_scene('two_room', 0)


def test_depth_points_lie_on_the_surface(scene) -> None:
    model = sim_camera(width=32, height=32)
    k = model.intrinsics
    points = depth_points(RgbdCamera(scene, model).render(scene.start_pose).depth, scene.start_pose, k)
    distance = scene.raycasting_scene().compute_distance(o3d.core.Tensor(points.astype(np.float32))).numpy()
    assert len(points) > 500 and np.all(distance < 0.01)


def test_looking_around_covers_more_than_one_view_and_the_curve_only_grows(scene) -> None:
    start = scene.start_pose
    yaw, _ = yaw_pitch(start)
    around = [camera_pose(start.position, yaw=yaw + turn) for turn in np.linspace(0, 2 * np.pi, 6, endpoint=False)]
    one = frames_coverage(scene, around[:1], size=64, surface_points=20_000)
    all_six = frames_coverage(scene, around, size=64, surface_points=20_000)
    assert 0.0 < one.final < all_six.final <= 1.0
    assert all_six.curve[0] == pytest.approx(one.final)
    assert np.all(np.diff(all_six.curve) >= 0) and all_six.added.sum() == pytest.approx(all_six.final)
    assert all_six.adding_share() == 1.0  # every new heading shows new surface


def test_the_same_view_twice_adds_nothing_the_second_time(scene) -> None:
    twice = frames_coverage(scene, [scene.start_pose, scene.start_pose], size=64, surface_points=20_000)
    assert twice.added[1] == 0.0 and twice.adding_share() == 0.5


def test_no_frames_cover_nothing(scene) -> None:
    none = frames_coverage(scene, [], size=64, surface_points=20_000)
    assert none.final == 0.0 and none.adding_share() == 0.0 and len(none.curve) == 0


def test_the_path_to_a_coverage_runs_along_the_frames_to_the_first_that_reaches_it() -> None:
    curve = np.array([0.2, 0.5, 0.9, 0.95])
    positions = np.array([[0.0, 0.0, 1.0], [3.0, 4.0, 1.0], [3.0, 5.0, 1.0], [9.0, 5.0, 1.0]])
    coverage = Coverage(curve, np.diff(curve, prepend=0.0))
    assert path_to_share(coverage, positions, share=0.9) == pytest.approx(6.0)  # 5 m, then 1 m
    assert path_to_share(coverage, positions, share=0.1) == 0.0  # the first frame
    assert path_to_share(coverage, positions, share=0.96) is None


def test_the_coverage_after_some_frames_is_that_frames_point_of_the_curve_or_the_last() -> None:
    curve = np.array([0.2, 0.5, 0.9, 0.95])
    coverage = Coverage(curve, np.diff(curve, prepend=0.0))
    assert coverage.at(1) == 0.2 and coverage.at(3) == 0.9
    assert coverage.at(200) == 0.95  # an episode that ended before 200 frames keeps its last coverage
    assert Coverage(np.zeros(0), np.zeros(0)).at(5) == 0.0
    with pytest.raises(ValueError, match='at least 1'):
        coverage.at(0)
