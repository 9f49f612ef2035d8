"""Differentiable tile rasteriser of Gaussian surfels in plain PyTorch (CPU or CUDA).

A surfel is a flat Gaussian: centre, rotation, two scales along its tangent axes
(the third axis is its normal). Its covariance R diag(s_u^2, s_v^2, 0) R^T is
projected to the image with the perspective Jacobian (EWA splatting), dilated by
``dilation`` pixels^2 for stability, and surfels are alpha-composited front to
back per 16x16 tile:

    w_i = alpha_i * prod_{j<i} (1 - alpha_j),   alpha_i = min(0.99, o_i exp(-d^T S_i^-1 d / 2))

giving colour, depth, confidence and normal maps (sum of w_i f_i) and the opacity
map (sum of w_i). Gradients come from autograd; each tile is recomputed in the
backward pass (checkpointing), so memory stays that of one tile.
"""

from __future__ import annotations

from typing import NamedTuple

import torch
from torch.utils.checkpoint import checkpoint

ALPHA_MIN = 1.0 / 255.0
ALPHA_MAX = 0.99


class Camera(NamedTuple):
    """Pinhole camera; ``rotation`` and ``position`` map the optical frame to the world."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    rotation: torch.Tensor  # (3, 3)
    position: torch.Tensor  # (3,)


class Surfels(NamedTuple):
    """Gaussian surfels; every field has N rows."""

    means: torch.Tensor  # (N, 3) world
    quaternions: torch.Tensor  # (N, 4) w, x, y, z, not necessarily unit
    scales: torch.Tensor  # (N, 2) metres along the tangent axes
    colours: torch.Tensor  # (N, 3) in [0, 1]
    opacities: torch.Tensor  # (N,) in [0, 1]
    confidences: torch.Tensor  # (N,) in [0, 1]


class Projected(NamedTuple):
    """Surfels in the image: pixel centres, inverse 2D covariances (a, b, c), depth, 3-sigma radius."""

    centres: torch.Tensor  # (N, 2)
    conics: torch.Tensor  # (N, 3): [[a, b], [b, c]] is the inverse covariance
    depths: torch.Tensor  # (N,)
    radii: torch.Tensor  # (N,)
    normals: torch.Tensor  # (N, 3) camera frame, facing the camera
    visible: torch.Tensor  # (N,) bool


class Render(NamedTuple):
    """Rendered maps, (H, W, C) or (H, W); depth and confidence are alpha-weighted sums."""

    colour: torch.Tensor
    depth: torch.Tensor
    opacity: torch.Tensor
    confidence: torch.Tensor
    normal: torch.Tensor


def quaternion_matrices(q: torch.Tensor) -> torch.Tensor:
    """Rotation matrices (N, 3, 3) of quaternions (N, 4) in w, x, y, z order."""
    w, x, y, z = (q / q.norm(dim=1, keepdim=True)).unbind(1)
    return torch.stack([
        1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
        2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
        2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
    ], dim=1).reshape(-1, 3, 3)


def project(surfels: Surfels, camera: Camera, *, near: float = 0.05, dilation: float = 0.3) -> Projected:
    """Project surfels into ``camera`` (differentiable in every surfel field)."""
    world_to_camera = camera.rotation.T
    p = (surfels.means - camera.position) @ world_to_camera.T
    x, y, z = p.unbind(1)
    z_safe = z.clamp(min=near)
    rotation = world_to_camera @ quaternion_matrices(surfels.quaternions)
    tangents = rotation[:, :, :2] * surfels.scales[:, None, :]  # (N, 3, 2) in the camera frame
    zeros = torch.zeros_like(z)
    jacobian = torch.stack([
        camera.fx / z_safe, zeros, -camera.fx * x / z_safe**2,
        zeros, camera.fy / z_safe, -camera.fy * y / z_safe**2,
    ], dim=1).reshape(-1, 2, 3)
    m = jacobian @ tangents
    cov = m @ m.transpose(1, 2)
    a, b, c = cov[:, 0, 0] + dilation, cov[:, 0, 1], cov[:, 1, 1] + dilation
    det = a * c - b * b
    conics = torch.stack([c / det, -b / det, a / det], dim=1)
    spread = 0.5 * (a + c) + torch.sqrt((0.25 * (a - c) ** 2 + b * b).clamp(min=1e-12))
    radii = 3.0 * torch.sqrt(spread)
    centres = torch.stack([camera.fx * x / z_safe + camera.cx, camera.fy * y / z_safe + camera.cy], dim=1)
    normals = rotation[:, :, 2]
    normals = torch.where(((normals * p).sum(1) > 0)[:, None], -normals, normals)
    with torch.no_grad():
        inside = (centres[:, 0] + radii > -0.5) & (centres[:, 0] - radii < camera.width - 0.5) & \
                 (centres[:, 1] + radii > -0.5) & (centres[:, 1] - radii < camera.height - 0.5)
        visible = (z > near) & inside
    return Projected(centres, conics, z, radii, normals, visible)


def _composite(pixels: torch.Tensor, centres: torch.Tensor, conics: torch.Tensor, opacities: torch.Tensor,
               features: torch.Tensor) -> torch.Tensor:
    """Front-to-back compositing of depth-sorted surfels at ``pixels`` (P, 2) -> (P, F + 1)."""
    d = pixels[:, None, :] - centres[None, :, :]
    power = -0.5 * (conics[:, 0] * d[..., 0] ** 2 + 2 * conics[:, 1] * d[..., 0] * d[..., 1] + conics[:, 2] * d[..., 1] ** 2)
    alpha = (opacities[None, :] * torch.exp(power.clamp(max=0.0))).clamp(max=ALPHA_MAX)
    alpha = torch.where(alpha < ALPHA_MIN, torch.zeros_like(alpha), alpha)
    transmittance = torch.cumprod(1.0 - alpha, dim=1)
    transmittance = torch.cat([torch.ones_like(transmittance[:, :1]), transmittance[:, :-1]], dim=1)
    weights = alpha * transmittance
    return torch.cat([weights @ features, weights.sum(1, keepdim=True)], dim=1)


def rasterize(surfels: Surfels, camera: Camera, *, tile: int = 16, background: float = 0.0) -> Render:
    """Render colour, depth, opacity, confidence and normal maps of ``surfels`` seen from ``camera``."""
    projected = project(surfels, camera)
    features = torch.cat([surfels.colours, projected.depths[:, None], surfels.confidences[:, None], projected.normals], 1)
    order = torch.argsort(projected.depths.detach())
    order = order[projected.visible[order]]
    dtype, device = surfels.means.dtype, surfels.means.device
    ys, xs = torch.meshgrid(torch.arange(tile, device=device), torch.arange(tile, device=device), indexing='ij')
    offsets = torch.stack([xs.reshape(-1), ys.reshape(-1)], 1).to(dtype)
    width, height = camera.width, camera.height
    tiles_x, tiles_y = -(-width // tile), -(-height // tile)
    rows = []
    centres, radii = projected.centres.detach(), projected.radii.detach()
    for ty in range(tiles_y):
        row = []
        for tx in range(tiles_x):
            x0, y0 = tx * tile, ty * tile  # pixel (i, j) is centred on image coordinates (i, j)
            hit = (centres[order, 0] + radii[order] > x0 - 0.5) & (centres[order, 0] - radii[order] < x0 + tile - 0.5) & \
                  (centres[order, 1] + radii[order] > y0 - 0.5) & (centres[order, 1] - radii[order] < y0 + tile - 0.5)
            ids = order[hit]
            if len(ids) == 0:
                row.append(torch.zeros(tile * tile, features.shape[1] + 1, dtype=dtype, device=device))
                continue
            pixels = offsets + torch.tensor([x0, y0], dtype=dtype, device=device)
            args = (pixels, projected.centres[ids], projected.conics[ids], surfels.opacities[ids], features[ids])
            if torch.is_grad_enabled():
                row.append(checkpoint(_composite, *args, use_reentrant=False))
            else:
                row.append(_composite(*args))
        rows.append(torch.stack(row).reshape(tiles_x, tile, tile, -1).permute(1, 0, 2, 3).reshape(tile, tiles_x * tile, -1))
    out = torch.cat(rows, 0)[:height, :width]
    opacity = out[..., -1]
    colour = out[..., :3] + background * (1.0 - opacity[..., None])
    return Render(colour, out[..., 3], opacity, out[..., 4], out[..., 5:8])
