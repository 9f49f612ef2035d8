"""Differentiable tile rasteriser of Gaussian surfels in plain PyTorch (CPU or CUDA).

A surfel is a flat Gaussian: centre, rotation, two scales along its tangent axes
(the third axis is its normal). Its covariance R diag(s_u^2, s_v^2, 0) R^T is
projected to the image with the perspective Jacobian (EWA splatting), dilated by
``dilation`` pixels^2 for stability, and surfels are alpha-composited front to
back per pixel:

    w_i = alpha_i * prod_{j<i} (1 - alpha_j),   alpha_i = min(0.99, o_i exp(-d^T S_i^-1 d / 2))

giving colour, depth, confidence and normal maps (sum of w_i f_i) and the opacity
map (sum of w_i). Work and memory grow with the (pixel, surfel) pairs where a
surfel's alpha reaches 1/255, as in 3DGS's per-tile lists but with one-pixel tiles,
which plain tensor operations handle without a Python loop over tiles; gradients
come from autograd.
"""

from __future__ import annotations

from typing import NamedTuple

import torch

ALPHA_MIN = 1.0 / 255.0
ALPHA_MAX = 0.99
FRUSTUM_MARGIN = 1.3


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
    # The perspective Jacobian is a poor linearisation far outside the view (3DGS clamps it
    # at 1.3 times the half field of view); surfels centred out there are culled below.
    limit_x = FRUSTUM_MARGIN * max(camera.cx + 0.5, camera.width - 0.5 - camera.cx) / camera.fx
    limit_y = FRUSTUM_MARGIN * max(camera.cy + 0.5, camera.height - 0.5 - camera.cy) / camera.fy
    tx = (x / z_safe).clamp(-limit_x, limit_x)
    ty = (y / z_safe).clamp(-limit_y, limit_y)
    jacobian = torch.stack([
        camera.fx / z_safe, zeros, -camera.fx * tx / z_safe,
        zeros, camera.fy / z_safe, -camera.fy * ty / z_safe,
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
        in_frustum = ((x / z_safe).abs() <= limit_x) & ((y / z_safe).abs() <= limit_y)
        visible = (z > near) & inside & in_frustum
    return Projected(centres, conics, z, radii, normals, visible)


def _pairs(projected: Projected, opacities: torch.Tensor, width: int, height: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Every (pixel, surfel) pair where the surfel's alpha reaches ALPHA_MIN, by pixel then depth."""
    ids = torch.nonzero(projected.visible & (opacities.detach() >= ALPHA_MIN)).squeeze(1)
    if not len(ids):
        empty = torch.zeros(0, dtype=torch.int64, device=ids.device)
        return empty, empty
    centres, conics, o = projected.centres.detach()[ids], projected.conics.detach()[ids], opacities.detach()[ids]
    # alpha = o exp(-q/2) >= ALPHA_MIN needs q <= 2 ln(o / ALPHA_MIN): the box half-size in sigmas.
    sigma = projected.radii.detach()[ids] / 3.0
    half = torch.ceil(sigma * torch.sqrt(2.0 * torch.log(o / ALPHA_MIN).clamp(min=0.0))).clamp(max=width + height).long()
    pixel_ids, surfel_ids = [], []
    base = torch.round(centres).long()
    for size in torch.unique(half).tolist():
        group = torch.nonzero(half == size).squeeze(1)
        span = torch.arange(-size, size + 1, device=ids.device)
        dy, dx = torch.meshgrid(span, span, indexing='ij')
        px = base[group, 0, None] + dx.reshape(1, -1)
        py = base[group, 1, None] + dy.reshape(1, -1)
        ddx, ddy = px - centres[group, 0, None], py - centres[group, 1, None]
        c = conics[group]
        q = c[:, 0, None] * ddx**2 + 2 * c[:, 1, None] * ddx * ddy + c[:, 2, None] * ddy**2
        keep = (px >= 0) & (px < width) & (py >= 0) & (py < height) & \
               (torch.clamp(o[group, None] * torch.exp(-0.5 * q), max=ALPHA_MAX) >= ALPHA_MIN)
        rows, cols = torch.nonzero(keep, as_tuple=True)
        pixel_ids.append(py[rows, cols] * width + px[rows, cols])
        surfel_ids.append(ids[group[rows]])
    pixel_ids, surfel_ids = torch.cat(pixel_ids), torch.cat(surfel_ids)
    rank = torch.empty_like(projected.depths, dtype=torch.int64)
    rank[torch.argsort(projected.depths.detach())] = torch.arange(len(rank), device=rank.device)
    order = torch.argsort(pixel_ids * len(rank) + rank[surfel_ids])
    return pixel_ids[order], surfel_ids[order]


class _PairTerms(NamedTuple):
    """Per (pixel, surfel) pair, sorted by pixel then depth: what compositing needs."""

    pixel_ids: torch.Tensor  # into the stacked images: camera * H * W + row * W + column
    dx: torch.Tensor  # pixel centre minus projected centre
    dy: torch.Tensor
    conics: torch.Tensor  # (P, 3)
    opacities: torch.Tensor
    features: torch.Tensor  # (P, F)


def _pair_terms(surfels: Surfels, camera: Camera, first_pixel: int) -> _PairTerms:
    projected = project(surfels, camera)
    features = torch.cat([surfels.colours, projected.depths[:, None], surfels.confidences[:, None], projected.normals,
                          torch.ones_like(projected.depths)[:, None]], 1)
    pixel_ids, surfel_ids = _pairs(projected, surfels.opacities, camera.width, camera.height)
    dtype = surfels.means.dtype
    xs = (pixel_ids % camera.width).to(dtype)
    ys = torch.div(pixel_ids, camera.width, rounding_mode='floor').to(dtype)
    return _PairTerms(pixel_ids + first_pixel, xs - projected.centres[surfel_ids, 0], ys - projected.centres[surfel_ids, 1],
                      projected.conics[surfel_ids], surfels.opacities[surfel_ids], features[surfel_ids])


def _composite(terms: _PairTerms, pixels: int, channels: int, *, dtype, device) -> torch.Tensor:
    """Front-to-back compositing of every pixel's pairs: (pixels, channels) of sum w_i f_i."""
    out = torch.zeros(pixels, channels, dtype=dtype, device=device)
    if not len(terms.pixel_ids):
        return out
    counts = torch.bincount(terms.pixel_ids, minlength=pixels)
    starts = torch.cumsum(counts, 0) - counts
    slot = torch.arange(len(terms.pixel_ids), device=device) - starts[terms.pixel_ids]
    c, dx, dy = terms.conics, terms.dx, terms.dy
    power = -0.5 * (c[:, 0] * dx**2 + 2 * c[:, 1] * dx * dy + c[:, 2] * dy**2)
    alpha = (terms.opacities * torch.exp(power.clamp(max=0.0))).clamp(max=ALPHA_MAX)
    alpha = torch.where(alpha < ALPHA_MIN, torch.zeros_like(alpha), alpha)
    # Each pixel's pairs along a row, in depth order: w_i = alpha_i prod_{j<i} (1 - alpha_j).
    keep = torch.ones(pixels, int(counts.max()) + 1, dtype=dtype, device=device)
    keep = keep.index_put((terms.pixel_ids, slot + 1), 1.0 - alpha)
    transmittance = torch.cumprod(keep, dim=1)[terms.pixel_ids, slot]
    return out.index_add(0, terms.pixel_ids, (alpha * transmittance)[:, None] * terms.features)


def _maps(out: torch.Tensor, background: float) -> Render:
    opacity = out[..., -1]
    colour = out[..., :3] + background * (1.0 - opacity[..., None])
    return Render(colour, out[..., 3], opacity, out[..., 4], out[..., 5:8])


def rasterize(surfels: Surfels, camera: Camera, *, background: float = 0.0) -> Render:
    """Render colour, depth, opacity, confidence and normal maps of ``surfels`` seen from ``camera``.

    Surfels are binned per pixel (a pixel is its own tile) by the box where their
    alpha can reach ALPHA_MIN, so the work grows with the pairs that matter, not with
    tiles times surfels; each pixel's list is composited front to back.
    """
    return Render(*(maps[0] for maps in rasterize_many(surfels, [camera], background=background)))


def rasterize_many(surfels: Surfels, cameras: list[Camera], *, background: float = 0.0) -> Render:
    """Render from several cameras of one image size at once: maps with a leading camera axis."""
    width, height = cameras[0].width, cameras[0].height
    if any((c.width, c.height) != (width, height) for c in cameras):
        raise ValueError('rasterize_many needs cameras of one image size')
    size = width * height
    parts = [_pair_terms(surfels, camera, k * size) for k, camera in enumerate(cameras)]
    terms = _PairTerms(*(torch.cat(fields) for fields in zip(*parts)))
    out = _composite(terms, len(cameras) * size, terms.features.shape[1], dtype=surfels.means.dtype,
                     device=surfels.means.device)
    return _maps(out.reshape(len(cameras), height, width, -1), background)
