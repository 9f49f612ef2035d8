"""Map quality behaves as its definitions say, and test views avoid the trajectory."""

from __future__ import annotations

import numpy as np
import pytest

from asr_experiments.map_quality import completeness_accuracy, sample_test_views
from asr_sim_bridge.sim.builtin_scenes import builtin_scene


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
