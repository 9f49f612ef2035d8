"""FisherRF's view utility on the surfel map: the expected information gain of a candidate view.

FisherRF (Jiang et al., 2023) scores a view by tr(H_view (H_train + damping I)^-1), H the
Fisher information J^T J of the rendered colour image with respect to the Gaussians'
parameters (the Laplace approximation of the rendering loss's Hessian), kept diagonal. Its
diagonal is the sum over pixels and channels of the squared derivatives, which this module
estimates from the rasteriser's own gradients with Rademacher probes g:
E[(J^T g)^2] = diag(J^T J), one backward pass per probe and view. The training views are the
map's keyframes, seen at the scoring resolution; with more than ``train_views`` of them a
seeded sample stands for all (scaled to their number). Probes and the sample come from a
generator seeded with the keyframe count, so that the node and the headless runner score
the same map alike. Space the map holds no Gaussians in yet carries no information here, as
in FisherRF.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch

from asr_mapping.rasterizer import Backend, Camera, Surfels, rasterize_many

PARAMETER_FIELDS = ('means', 'quaternions', 'scales', 'colours', 'opacities')


class FisherConfig(NamedTuple):
    """The estimate's cost and the prior FisherRF adds to the training information."""

    probes: int = 2  # Rademacher probes per view
    train_views: int = 16  # keyframes that stand for all of them
    damping: float = 0.1  # FisherRF's lambda: the information a parameter holds before any view


def _leaves(surfels: Surfels) -> tuple[Surfels, list[torch.Tensor]]:
    """The surfels with their parameter fields as fresh leaves that collect gradients."""
    fields = {name: getattr(surfels, name).detach().clone().requires_grad_(True) for name in PARAMETER_FIELDS}
    return surfels._replace(confidences=surfels.confidences.detach(), **fields), list(fields.values())


def view_information(surfels: Surfels, camera: Camera, *, probes: int, generator: torch.Generator,
                     backend: Backend = Backend.AUTO) -> torch.Tensor:
    """The diagonal Fisher information (P,) of one view's colour render, P the flattened parameters."""
    leaves, fields = _leaves(surfels)
    total = torch.zeros(sum(f.numel() for f in fields), dtype=surfels.means.dtype, device=surfels.means.device)
    with torch.enable_grad():
        colour = rasterize_many(leaves, [camera], backend=backend).colour
        for probe in range(probes):
            signs = torch.randint(0, 2, colour.shape, generator=generator, device='cpu').to(colour) * 2 - 1
            grads = torch.autograd.grad(colour, fields, grad_outputs=signs, retain_graph=probe < probes - 1,
                                        allow_unused=True)
            flat = torch.cat([torch.zeros_like(f).ravel() if g is None else g.ravel() for f, g in zip(fields, grads)])
            total += flat.square()
    return total / probes


def information_gain(surfels: Surfels, candidates: list[Camera], training: list[Camera], *,
                     config: FisherConfig = FisherConfig(), seed: int = 0,
                     backend: Backend = Backend.AUTO) -> np.ndarray:
    """Each candidate's expected information gain, tr(H_view (H_train + damping)^-1), diagonal H."""
    if not candidates:
        return np.zeros(0)
    if len(surfels.means) == 0:
        return np.zeros(len(candidates))
    generator = torch.Generator().manual_seed(seed)
    sample = training
    if len(training) > config.train_views:
        picks = torch.randperm(len(training), generator=generator)[:config.train_views].tolist()
        sample = [training[i] for i in sorted(picks)]
    def information(camera: Camera) -> torch.Tensor:
        return view_information(surfels, camera, probes=config.probes, generator=generator, backend=backend)

    held = sum((information(camera) for camera in sample), start=torch.zeros((), device=surfels.means.device))
    denominator = held * (len(training) / max(len(sample), 1)) + config.damping
    return np.asarray([float((information(camera) / denominator).sum()) for camera in candidates])
