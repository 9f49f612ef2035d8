"""Per-surfel confidence from how it has been seen, as ActiveGS defines it (not trained).

    confidence = clamp(exp(1 - |mean unit view direction|) * sum_views (1 - d / d_max) cos(theta), 0, 1)

``d`` is the camera's distance to the surfel, ``theta`` the angle between the
surfel's normal and the direction to the camera. Close, frontal views add most;
views from diverse directions shorten the mean direction and raise the factor.
"""

from __future__ import annotations

from typing import NamedTuple

import torch


class ViewRecord(NamedTuple):
    """Running sums per surfel: unit directions to the cameras and the view weights."""

    direction_sum: torch.Tensor  # (N, 3)
    views: torch.Tensor  # (N,) how many views saw the surfel
    weight_sum: torch.Tensor  # (N,)


def empty_record(n: int, *, dtype=torch.float32, device=None) -> ViewRecord:
    return ViewRecord(torch.zeros(n, 3, dtype=dtype, device=device), torch.zeros(n, dtype=dtype, device=device),
                      torch.zeros(n, dtype=dtype, device=device))


def add_view(record: ViewRecord, *, means: torch.Tensor, normals: torch.Tensor, camera_position: torch.Tensor,
             seen: torch.Tensor, d_max: float) -> ViewRecord:
    """The record after one view from ``camera_position`` of the surfels where ``seen`` is true."""
    offset = camera_position - means
    distance = offset.norm(dim=1).clamp(min=1e-9)
    direction = offset / distance[:, None]
    cosine = (direction * normals).sum(1).abs()
    weight = ((1.0 - distance / d_max).clamp(min=0.0) * cosine) * seen
    return ViewRecord(record.direction_sum + direction * seen[:, None], record.views + seen, record.weight_sum + weight)


def confidence(record: ViewRecord) -> torch.Tensor:
    """Confidence (N,) in [0, 1]; 0 for surfels never seen."""
    mean_length = record.direction_sum.norm(dim=1) / record.views.clamp(min=1.0)
    return (torch.exp(1.0 - mean_length) * record.weight_sum).clamp(0.0, 1.0) * (record.views > 0)


def select(record: ViewRecord, keep: torch.Tensor) -> ViewRecord:
    """The record of the surfels kept by a boolean mask or index."""
    return ViewRecord(*(field[keep] for field in record))


def concatenate(a: ViewRecord, b: ViewRecord) -> ViewRecord:
    return ViewRecord(*(torch.cat([x, y]) for x, y in zip(a, b)))
