"""Metrics behave as their definitions say, and test views avoid the trajectory."""

from __future__ import annotations

import numpy as np
import pytest

from asr_mapping.metrics import completeness_accuracy, depth_mae, psnr, sample_test_views, ssim
from asr_sim_bridge.sim.builtin_scenes import builtin_scene


def test_psnr_and_ssim() -> None:
    rng = np.random.default_rng(0)
    image = rng.random((32, 32, 3))
    assert psnr(image, image) == float('inf')
    assert ssim(image, image) == pytest.approx(1.0)
    noisy = np.clip(image + rng.normal(0, 0.1, image.shape), 0, 1)
    assert psnr(noisy, image) == pytest.approx(10 * np.log10(1 / np.mean((noisy - image) ** 2)))
    assert 0.0 < ssim(noisy, image) < 0.95
    assert ssim(np.zeros_like(image), image) < 0.1


def test_depth_mae_counts_missing_predictions() -> None:
    truth = np.array([[1.0, 2.0], [0.0, 3.0]])
    prediction = np.array([[1.5, np.nan], [5.0, 3.0]])
    assert depth_mae(prediction, truth) == pytest.approx((0.5 + 2.0 + 0.0) / 3)


def test_completeness_and_accuracy_at_5_cm() -> None:
    surface = np.stack([np.linspace(0, 1, 101), np.zeros(101), np.zeros(101)], 1)
    half = surface[:50] + [0, 0.03, 0]  # covers the first half, 3 cm off
    stray = np.array([[0.5, 1.0, 0.0]])
    completeness, accuracy = completeness_accuracy(np.vstack([half, stray]), surface)
    assert completeness == pytest.approx(53 / 101)  # points up to 0.52 m lie within 5 cm of the last centre
    assert accuracy == pytest.approx(50 / 51)
    assert completeness_accuracy(np.zeros((0, 3)), surface) == (0.0, 0.0)


def test_views_lie_in_free_space_away_from_the_trajectory() -> None:
    scene = builtin_scene('two_room', 0)
    trajectory = np.array([scene.start_pose.position])
    views = sample_test_views(scene.free_space, 200, seed=3, trajectory=trajectory)
    positions = np.array([v.position for v in views])
    assert len(views) == 200
    assert scene.free_space.contains(positions).all()
    assert np.linalg.norm(positions - trajectory[0], axis=1).min() >= 0.3
    forwards = np.array([v.forward for v in views])
    assert abs(forwards.mean(axis=0)).max() < 0.15  # orientations spread over the sphere
    assert np.allclose([np.linalg.det(v.rotation) for v in views], 1.0)
