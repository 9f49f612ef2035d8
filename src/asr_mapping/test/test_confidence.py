"""Confidence rises with views and with the diversity of their directions, as the formula says."""

from __future__ import annotations

import math

import pytest
import torch

from asr_mapping.confidence import add_view, confidence, empty_record

MEAN = torch.tensor([[0.0, 0.0, 0.0]])
NORMAL = torch.tensor([[0.0, 0.0, 1.0]])
SEEN = torch.tensor([1.0])


def view(record, position, d_max=4.0):
    return add_view(record, means=MEAN, normals=NORMAL, camera_position=torch.tensor(position), seen=SEEN, d_max=d_max)


def test_one_frontal_view_gives_the_formula_value() -> None:
    record = view(empty_record(1), [0.0, 0.0, 2.0])
    assert float(confidence(record)[0]) == pytest.approx((1 - 2.0 / 4.0) * 1.0)  # exp(1 - 1) = 1


def test_more_views_raise_confidence_until_it_saturates() -> None:
    record = empty_record(1)
    values = []
    for _ in range(4):
        record = view(record, [0.0, 0.0, 3.0])
        values.append(float(confidence(record)[0]))
    assert values == pytest.approx([0.25, 0.5, 0.75, 1.0])


def test_diverse_directions_beat_repeated_ones() -> None:
    same = view(view(empty_record(1), [0.0, 0.0, 3.0]), [0.0, 0.0, 3.0])
    tilt = math.radians(40)
    a = [3 * math.sin(tilt), 0.0, 3 * math.cos(tilt)]
    b = [-3 * math.sin(tilt), 0.0, 3 * math.cos(tilt)]
    diverse = view(view(empty_record(1), a), b)
    expected = math.exp(1 - math.cos(tilt)) * 2 * 0.25 * math.cos(tilt)
    assert float(confidence(diverse)[0]) == pytest.approx(expected)
    assert float(confidence(diverse)[0]) / (2 * 0.25 * math.cos(tilt)) > float(confidence(same)[0]) / 0.5


def test_unseen_and_far_surfels_have_no_confidence() -> None:
    assert float(confidence(empty_record(1))[0]) == 0.0
    far = view(empty_record(1), [0.0, 0.0, 5.0], d_max=4.0)
    assert float(confidence(far)[0]) == 0.0
    unseen = add_view(empty_record(1), means=MEAN, normals=NORMAL, camera_position=torch.tensor([0.0, 0, 1.0]),
                      seen=torch.tensor([0.0]), d_max=4.0)
    assert float(confidence(unseen)[0]) == 0.0
