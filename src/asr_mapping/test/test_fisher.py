"""FisherRF's information gain on the surfel map: what the training views hold lowers a view's gain, a view of
no surfel gains nothing, and the estimate is the exact diagonal on average and seeded."""

from __future__ import annotations

import numpy as np
import torch

from asr_mapping.fisher import PARAMETER_FIELDS, FisherConfig, information_gain, view_information
from asr_mapping.rasterizer import Camera, Surfels, rasterize_many


def camera(yaw: float = 0.0, width: int = 12, height: int = 10) -> Camera:
    c, s = np.cos(yaw), np.sin(yaw)
    rotation = torch.tensor([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]], dtype=torch.float32)
    return Camera(width, height, 10.0, 10.0, (width - 1) / 2, (height - 1) / 2, rotation, torch.zeros(3))


def wall(n: int = 40, seed: int = 0) -> Surfels:
    """Surfels on a patch 2 m in front of the camera at yaw 0."""
    g = torch.Generator().manual_seed(seed)
    means = torch.stack([torch.rand(n, generator=g) - 0.5, torch.rand(n, generator=g) - 0.5, torch.full((n,), 2.0)], 1)
    return Surfels(means, torch.tensor([[1.0, 0, 0, 0]]).repeat(n, 1), torch.full((n, 2), 0.08),
                   torch.rand(n, 3, generator=g), torch.full((n,), 0.8), torch.ones(n))


def exact_diagonal(surfels: Surfels, view: Camera) -> torch.Tensor:
    """diag(J^T J) of the colour render, one backward pass per pixel and channel."""
    leaves = {name: getattr(surfels, name).detach().clone().requires_grad_(True) for name in PARAMETER_FIELDS}
    colour = rasterize_many(surfels._replace(**leaves), [view]).colour.ravel()
    total = torch.zeros(sum(v.numel() for v in leaves.values()))
    for k in range(len(colour)):
        grads = torch.autograd.grad(colour[k], list(leaves.values()), retain_graph=True, allow_unused=True)
        total += torch.cat([torch.zeros(v.numel()) if g is None else g.ravel()
                            for v, g in zip(leaves.values(), grads)]).square()
    return total


def test_the_probes_estimate_the_exact_diagonal_on_average() -> None:
    surfels, view = wall(12), camera(width=6, height=5)
    exact = exact_diagonal(surfels, view)
    estimate = view_information(surfels, view, probes=400, generator=torch.Generator().manual_seed(1))
    assert exact.sum() > 0
    assert float((estimate - exact).abs().sum() / exact.sum()) < 0.15


def test_what_the_training_views_hold_lowers_a_views_gain() -> None:
    surfels, view = wall(), camera()
    config = FisherConfig(probes=4)
    unseen = information_gain(surfels, [view], [camera(yaw=np.pi)], config=config, seed=3)  # training looked away
    seen = information_gain(surfels, [view], [view, view], config=config, seed=3)
    assert unseen[0] > 0 and seen[0] < 0.1 * unseen[0]


def test_a_view_of_no_surfel_gains_nothing_and_an_empty_map_gives_zeros() -> None:
    surfels = wall()
    gains = information_gain(surfels, [camera(yaw=np.pi), camera()], [camera(yaw=0.3)], seed=0)
    assert gains[0] == 0 and gains[1] > 0
    empty = Surfels(*(field[:0] for field in surfels))
    assert information_gain(empty, [camera(), camera()], [camera()]).tolist() == [0.0, 0.0]
    assert len(information_gain(surfels, [], [camera()])) == 0


def test_the_gain_is_seeded_and_a_sample_stands_for_many_training_views() -> None:
    surfels, views = wall(), [camera(yaw=y) for y in (0.0, 0.1, -0.1)]
    training = [camera(yaw=0.05 * k) for k in range(6)]
    config = FisherConfig(probes=2, train_views=3)
    first = information_gain(surfels, views, training, config=config, seed=7)
    assert np.array_equal(first, information_gain(surfels, views, training, config=config, seed=7))
    assert not np.array_equal(first, information_gain(surfels, views, training, config=config, seed=8))
