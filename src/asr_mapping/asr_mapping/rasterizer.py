"""Differentiable rasteriser of Gaussian surfels in plain PyTorch (CPU or CUDA).

A surfel is a flat Gaussian: centre, rotation, two scales along its tangent axes
(the third axis is its normal). Its covariance R diag(s_u^2, s_v^2, 0) R^T is
projected to the image with the perspective Jacobian (EWA splatting), dilated by
``dilation`` pixels^2 for stability, and surfels are alpha-composited front to
back per pixel:

    w_i = alpha_i * prod_{j<i} (1 - alpha_j),   alpha_i = min(0.99, o_i exp(-d^T S_i^-1 d / 2))

giving colour, depth, confidence and normal maps (sum of w_i f_i) and the opacity
map (sum of w_i). As in 3DGS, a pixel's list stops before the surfel that would take
its transmittance below T_MIN.

Two implementations: on the CPU the compiled one (``native``: projection and 16x16-tile
compositing in C++ with hand-written gradients to every surfel field, none to the
camera), and the PyTorch reference, which CUDA uses and which the tests compare the
native one with. The reference's work and memory grow with the
(pixel, surfel) pairs where a surfel's alpha reaches 1/255, as in 3DGS's per-tile lists
but with one-pixel tiles, which plain tensor operations handle without a Python loop
over tiles; its gradients come from autograd.
"""

from __future__ import annotations

import math
from enum import Enum
from typing import NamedTuple

import torch

from asr_mapping import native

ALPHA_MIN = 1.0 / 255.0
ALPHA_MAX = 0.99
T_MIN = 1e-4  # 3DGS: a pixel's list stops before the surfel that would take its transmittance below this
FRUSTUM_MARGIN = 1.3
NEAR = 0.05  # metres: nearer surfels are not drawn
DILATION = 0.3  # pixels^2 added to every projected covariance


class Backend(str, Enum):
    """Which compositor renders."""

    AUTO = 'auto'  # native on the CPU when it is built, the reference elsewhere
    NATIVE = 'native'  # the compiled CPU compositor (asr_mapping.native)
    REFERENCE = 'reference'  # plain PyTorch, any device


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


def _frustum_limits(camera: Camera) -> tuple[float, float]:
    """Largest |x/z| and |y/z| of a surfel centre that counts as in view (3DGS: 1.3 x the half view)."""
    return (FRUSTUM_MARGIN * max(camera.cx + 0.5, camera.width - 0.5 - camera.cx) / camera.fx,
            FRUSTUM_MARGIN * max(camera.cy + 0.5, camera.height - 0.5 - camera.cy) / camera.fy)


def project(surfels: Surfels, camera: Camera, *, near: float = NEAR, dilation: float = DILATION,
            rotations: torch.Tensor | None = None) -> Projected:
    """Project surfels into ``camera`` (differentiable in every surfel field).

    ``rotations`` are the surfels' rotation matrices when the caller has them already.
    """
    world_to_camera = camera.rotation.T
    p = (surfels.means - camera.position) @ world_to_camera.T
    x, y, z = p.unbind(1)
    z_safe = z.clamp(min=near)
    rotation = world_to_camera @ (quaternion_matrices(surfels.quaternions) if rotations is None else rotations)
    tangents = rotation[:, :, :2] * surfels.scales[:, None, :]  # (N, 3, 2) in the camera frame
    zeros = torch.zeros_like(z)
    # The perspective Jacobian is a poor linearisation far outside the view (3DGS clamps it
    # at 1.3 times the half field of view); surfels centred out there are culled below.
    limit_x, limit_y = _frustum_limits(camera)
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


def _in_view(surfels: Surfels, camera: Camera, *, near: float = NEAR) -> torch.Tensor:
    """Indices of the surfels whose centres lie in front of ``camera`` and within its frustum margin."""
    with torch.no_grad():
        p = (surfels.means - camera.position) @ camera.rotation
        z = p[:, 2].clamp(min=near)
        limit_x, limit_y = _frustum_limits(camera)
        return torch.nonzero((p[:, 2] > near) & ((p[:, 0] / z).abs() <= limit_x) & ((p[:, 1] / z).abs() <= limit_y) &
                             (surfels.opacities >= ALPHA_MIN)).squeeze(1)


class _Splats(NamedTuple):
    """Projected surfels of one or more cameras, each row tagged with its camera's first pixel."""

    centres: torch.Tensor  # (M, 2)
    conics: torch.Tensor  # (M, 3)
    radii: torch.Tensor  # (M,)
    depths: torch.Tensor  # (M,)
    opacities: torch.Tensor  # (M,)
    features: torch.Tensor  # (M, F)
    first_pixel: torch.Tensor  # (M,) int64: camera index x H x W


def _splats(surfels: Surfels, camera: Camera, camera_index: int, rotations: torch.Tensor) -> _Splats:
    # Projecting only the surfels in view (a cheap test first) keeps the cost of a camera
    # that sees a small part of a large map small.
    ids = _in_view(surfels, camera)
    surfels = Surfels(*(field[ids] for field in surfels))
    p = project(surfels, camera, rotations=rotations[ids])
    keep = torch.nonzero(p.visible).squeeze(1)
    features = torch.cat([surfels.colours, p.depths[:, None], surfels.confidences[:, None], p.normals,
                          torch.ones_like(p.depths)[:, None]], 1)
    first = torch.full((len(keep),), camera_index * camera.width * camera.height, dtype=torch.int64, device=ids.device)
    return _Splats(p.centres[keep], p.conics[keep], p.radii[keep], p.depths[keep], surfels.opacities[keep],
                   features[keep], first)


def _box_half(splats: _Splats, width: int, height: int) -> torch.Tensor:
    """Per splat, the half-size in pixels of the box outside which its alpha stays below ALPHA_MIN."""
    # alpha = o exp(-q/2) >= ALPHA_MIN needs q <= 2 ln(o / ALPHA_MIN): the box half-size in sigmas.
    sigma = splats.radii.detach() / 3.0
    o = splats.opacities.detach()
    half = torch.ceil(sigma * torch.sqrt(2.0 * torch.log(o / ALPHA_MIN).clamp(min=0.0)))
    return half.clamp(max=width + height).long()


def _pairs(splats: _Splats, width: int, height: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Every (pixel, splat) pair where the splat's alpha reaches ALPHA_MIN, by pixel then depth."""
    device = splats.first_pixel.device
    if not len(splats.depths):
        empty = torch.zeros(0, dtype=torch.int64, device=device)
        return empty, empty
    centres, conics, o = splats.centres.detach(), splats.conics.detach(), splats.opacities.detach()
    half = _box_half(splats, width, height)
    pixel_ids, splat_ids = [], []
    base = torch.round(centres).long()
    for size in torch.unique(half).tolist():
        group = torch.nonzero(half == size).squeeze(1)
        span = torch.arange(-size, size + 1, device=device)
        dy, dx = torch.meshgrid(span, span, indexing='ij')
        px = base[group, 0, None] + dx.reshape(1, -1)
        py = base[group, 1, None] + dy.reshape(1, -1)
        ddx, ddy = px - centres[group, 0, None], py - centres[group, 1, None]
        c = conics[group]
        q = c[:, 0, None] * ddx**2 + 2 * c[:, 1, None] * ddx * ddy + c[:, 2, None] * ddy**2
        keep = (px >= 0) & (px < width) & (py >= 0) & (py < height) & \
               (torch.clamp(o[group, None] * torch.exp(-0.5 * q), max=ALPHA_MAX) >= ALPHA_MIN)
        rows, cols = torch.nonzero(keep, as_tuple=True)
        pixel_ids.append(splats.first_pixel[group[rows]] + py[rows, cols] * width + px[rows, cols])
        splat_ids.append(group[rows])
    pixel_ids, splat_ids = torch.cat(pixel_ids), torch.cat(splat_ids)
    rank = torch.empty_like(splats.first_pixel)
    rank[torch.argsort(splats.depths.detach())] = torch.arange(len(rank), device=device)
    order = torch.argsort(pixel_ids * len(rank) + rank[splat_ids])
    return pixel_ids[order], splat_ids[order]


def _composite(splats: _Splats, pixel_ids: torch.Tensor, splat_ids: torch.Tensor, *, width: int,
               pixels: int) -> torch.Tensor:
    """Front-to-back compositing of every pixel's pairs: (pixels, F) of sum w_i f_i."""
    dtype, device = splats.features.dtype, splats.features.device
    out = torch.zeros(pixels, splats.features.shape[1], dtype=dtype, device=device)
    if not len(pixel_ids):
        return out
    local = pixel_ids - splats.first_pixel[splat_ids]
    dx = (local % width).to(dtype) - splats.centres[splat_ids, 0]
    dy = torch.div(local, width, rounding_mode='floor').to(dtype) - splats.centres[splat_ids, 1]
    c = splats.conics[splat_ids]
    power = -0.5 * (c[:, 0] * dx**2 + 2 * c[:, 1] * dx * dy + c[:, 2] * dy**2)
    alpha = (splats.opacities[splat_ids] * torch.exp(power.clamp(max=0.0))).clamp(max=ALPHA_MAX)
    alpha = torch.where(alpha < ALPHA_MIN, torch.zeros_like(alpha), alpha)
    # Per pixel, in depth order: w_i = alpha_i prod_{j<i} (1 - alpha_j), the product as the
    # exponential of a running sum of logs (float64: it runs over every pair of every pixel),
    # less the sum at the pixel's first pair.
    logs = torch.log1p(-alpha.double())
    running = torch.cumsum(logs, 0) - logs  # exclusive
    counts = torch.bincount(pixel_ids, minlength=pixels)
    starts = torch.cumsum(counts, 0) - counts
    before = running - running[starts[pixel_ids]]
    # The running sum falls along a pixel's list, so this cuts each list at its first surfel past T_MIN.
    counts_here = (before + logs) >= math.log(T_MIN)
    weights = torch.where(counts_here, alpha * torch.exp(before).to(dtype), torch.zeros_like(alpha))
    return out.index_add(0, pixel_ids, weights[:, None] * splats.features[splat_ids])


def _maps(out: torch.Tensor, background: float) -> Render:
    opacity = out[..., -1]
    colour = out[..., :3] + background * (1.0 - opacity[..., None])
    return Render(colour, out[..., 3], opacity, out[..., 4], out[..., 5:8])


def rasterize(surfels: Surfels, camera: Camera, *, background: float = 0.0, backend: Backend = Backend.AUTO) -> Render:
    """Render colour, depth, opacity, confidence and normal maps of ``surfels`` seen from ``camera``."""
    return Render(*(maps[0] for maps in rasterize_many(surfels, [camera], background=background, backend=backend)))


def use_native(backend: Backend, device: torch.device | str) -> bool:
    """Whether ``backend`` on ``device`` runs the native code (raises when NATIVE cannot)."""
    device = torch.device(device)
    if backend is Backend.REFERENCE:
        return False
    if device.type != 'cpu':
        if backend is Backend.NATIVE:
            raise ValueError(f'the native rasteriser runs on the CPU, not on {device}')
        return False
    if backend is Backend.NATIVE:
        native.load()  # raises with the reason it cannot be built
        return True
    return native.available()


def _native_render(surfels: Surfels, cameras: list[Camera]) -> torch.Tensor:
    """The whole render in native code (projection too): nothing will be differentiated."""
    dtype = surfels.means.dtype
    return native.render(*surfels, rotations=torch.stack([c.rotation for c in cameras]).to(dtype),
                         positions=torch.stack([c.position for c in cameras]).to(dtype),
                         intrinsics=_intrinsics(cameras),
                         layout=native.Layout(len(cameras), cameras[0].width, cameras[0].height),
                         near=NEAR, dilation=DILATION)


def _native_differentiable(surfels: Surfels, cameras: list[Camera]) -> torch.Tensor:
    """Projection and compositing in native code, each with its hand-written gradients."""
    dtype = surfels.means.dtype
    parts = [native.project(*surfels, rotation=c.rotation.to(dtype), position=c.position.to(dtype),
                            intrinsics=_intrinsics([c])[0], width=c.width, height=c.height, near=NEAR,
                            dilation=DILATION) for c in cameras]
    splats = native.Projected(*(torch.cat(fields) for fields in zip(*parts)))
    camera = torch.cat([torch.full((len(part.depths),), k, dtype=torch.int64) for k, part in enumerate(parts)])
    return native.composite(splats.centres, splats.conics, splats.opacities, splats.features, half=splats.half,
                            camera=camera, order=torch.argsort(splats.depths),
                            layout=native.Layout(len(cameras), cameras[0].width, cameras[0].height))


def _intrinsics(cameras: list[Camera]) -> torch.Tensor:
    return torch.tensor([[c.fx, c.fy, c.cx, c.cy] for c in cameras], dtype=torch.float64)


def rasterize_many(surfels: Surfels, cameras: list[Camera], *, background: float = 0.0,
                   backend: Backend = Backend.AUTO) -> Render:
    """Render from several cameras of one image size at once: maps with a leading camera axis.

    ``backend``: the compiled CPU compositor or the PyTorch reference (AUTO: native on
    the CPU when it is built).
    """
    width, height = cameras[0].width, cameras[0].height
    if any((c.width, c.height) != (width, height) for c in cameras):
        raise ValueError('rasterize_many needs cameras of one image size')
    native_here = use_native(backend, surfels.means.device)
    if native_here and not (torch.is_grad_enabled() and any(field.requires_grad for field in surfels)):
        return _maps(_native_render(surfels, cameras).reshape(len(cameras), height, width, -1), background)
    if native_here:
        return _maps(_native_differentiable(surfels, cameras).reshape(len(cameras), height, width, -1), background)
    rotations = quaternion_matrices(surfels.quaternions)
    splats = _Splats(*(torch.cat(fields) for fields in zip(*(
        _splats(surfels, camera, k, rotations) for k, camera in enumerate(cameras)))))
    pixel_ids, splat_ids = _pairs(splats, width, height)
    out = _composite(splats, pixel_ids, splat_ids, width=width, pixels=len(cameras) * width * height)
    return _maps(out.reshape(len(cameras), height, width, -1), background)
