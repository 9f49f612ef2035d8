"""Incremental Gaussian surfel map (paper III.B, ActiveGS-style): spawn, optimise a little, prune.

Per frame, at a reduced training resolution: render the map, spawn surfels where it
does not explain the frame (colour error, low opacity, or new geometry in front),
voxel-downsampled; run a fixed number of Adam iterations on the newest frame and
some history frames (L1 colour + depth, normal consistency with the depth's normals);
update every seen surfel's confidence; prune transparent surfels every few frames.
The amount of work per frame is fixed, so a frame sequence maps deterministically.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import NamedTuple

import cv2
import numpy as np
import torch

from asr_common.geometry import Intrinsics
from asr_mapping import confidence as conf
from asr_mapping.rasterizer import (
    Backend,
    Camera,
    Render,
    Surfels,
    quaternion_matrices,
    rasterize,
)


class MapConfig(NamedTuple):
    """Mapping settings; the defaults are the CPU ones (ActiveGS: full resolution, 2 cm spacing, 10 x 8 frames)."""

    train_width: int = 128  # at most the frames' own size (smaller frames train at theirs)
    train_height: int = 128
    iterations: int = 3
    history: int = 1  # history frames per iteration besides the newest
    spawn_spacing: float = 0.04
    spawn_scale: float = 0.6  # initial surfel scale per neighbour distance
    initial_opacity: float = 0.9
    max_scale: float = 0.05
    spawn_rgb_error: float = 0.15
    spawn_opacity: float = 0.5
    spawn_ahead: float = 0.05  # new geometry this share in front of the rendered depth
    depth_weight: float = 0.8
    normal_weight: float = 0.1
    lr_means: float = 5e-4
    lr_rotations: float = 5e-4
    lr_opacities: float = 1e-2
    lr_scales: float = 1e-2
    lr_colours: float = 1e-4
    prune_every: int = 5
    prune_opacity: float = 0.1
    depth_max: float = 4.0
    seed: int = 0
    backend: Backend = Backend.AUTO  # the rasteriser's compositor (native on the CPU)


class Keyframe(NamedTuple):
    """A frame at the training resolution."""

    rgb: torch.Tensor  # (h, w, 3) in [0, 1]
    depth: torch.Tensor  # (h, w) metres, 0 invalid
    normals: torch.Tensor  # (h, w, 3) camera frame, from the depth
    camera: Camera


class FrameStats(NamedTuple):
    """What one frame did to the map."""

    spawned: int
    pruned: int
    surfels: int
    loss: float


def training_camera(intrinsics: Intrinsics, train: tuple[int, int], rotation: np.ndarray, position: np.ndarray, *,
                    dtype=torch.float32, device=None) -> Camera:
    """The rasteriser's camera at the training (width, height), from the robot camera's intrinsics and a pose."""
    k = intrinsics.scaled(*train)
    return Camera(k.width, k.height, k.fx, k.fy, k.cx, k.cy, torch.as_tensor(rotation, dtype=dtype, device=device),
                  torch.as_tensor(position, dtype=dtype, device=device))


def back_project(depth: torch.Tensor, camera: Camera) -> torch.Tensor:
    """Camera-frame points (h, w, 3) of a depth image."""
    h, w = depth.shape
    v, u = torch.meshgrid(torch.arange(h, dtype=depth.dtype), torch.arange(w, dtype=depth.dtype), indexing='ij')
    return torch.stack([(u - camera.cx) / camera.fx * depth, (v - camera.cy) / camera.fy * depth, depth], -1)


def depth_normals(points: torch.Tensor) -> torch.Tensor:
    """Unit normals (h, w, 3) facing the camera from neighbouring points (one-sided at the border)."""
    padded = torch.nn.functional.pad(points.permute(2, 0, 1)[None], (1, 1, 1, 1), mode='replicate')[0].permute(1, 2, 0)
    dx = padded[1:-1, 2:] - padded[1:-1, :-2]
    dy = padded[2:, 1:-1] - padded[:-2, 1:-1]
    n = torch.cross(dx, dy, dim=-1)
    n = n / n.norm(dim=-1, keepdim=True).clamp(min=1e-12)
    return torch.where(((n * points).sum(-1) > 0)[..., None], -n, n)


def quaternions_from_normals(normals: torch.Tensor) -> torch.Tensor:
    """Quaternions (w, x, y, z) rotating +z onto each unit normal (N, 3)."""
    z = torch.tensor([0.0, 0.0, 1.0], dtype=normals.dtype)
    axis = torch.cross(z.expand_as(normals), normals, dim=1)
    w = 1.0 + normals[:, 2]
    q = torch.cat([w[:, None], axis], 1)
    flipped = w < 1e-6  # normal along -z: half a turn about x
    q[flipped] = torch.tensor([0.0, 1.0, 0.0, 0.0], dtype=normals.dtype)
    return q / q.norm(dim=1, keepdim=True)


class SurfelMap:
    """The Gaussian surfel map and its optimiser state."""

    def __init__(self, config: MapConfig = MapConfig(), *, device: str | torch.device = 'cpu') -> None:
        self.config = config
        self.device = torch.device(device)
        self._rng = np.random.default_rng(config.seed)
        empty = torch.zeros(0, 3, device=self.device)
        self.means, self.colours = empty.clone(), empty.clone()
        self.quaternions = torch.zeros(0, 4, device=self.device)
        self.log_scales = torch.zeros(0, 2, device=self.device)
        self.opacity_logits = torch.zeros(0, device=self.device)
        self.views = conf.empty_record(0, device=self.device)
        self.keyframes: list[Keyframe] = []
        self._errors: list[float] = []

    def __len__(self) -> int:
        return len(self.means)

    @classmethod
    def from_surfels(cls, surfels: Surfels, config: MapConfig = MapConfig(), *,
                     device: str | torch.device = 'cpu') -> SurfelMap:
        """A map holding ``surfels`` (e.g. read from a PLY), no keyframes and no views yet."""
        surfel_map = cls(config, device=device)
        opacities = surfels.opacities.detach().to(surfel_map.device).clamp(1e-6, 1 - 1e-6)
        surfel_map.means = surfels.means.detach().to(surfel_map.device).clone()
        surfel_map.quaternions = surfels.quaternions.detach().to(surfel_map.device).clone()
        surfel_map.log_scales = torch.log(surfels.scales.detach().to(surfel_map.device).clamp(min=1e-6))
        surfel_map.colours = surfels.colours.detach().to(surfel_map.device).clone()
        surfel_map.opacity_logits = torch.log(opacities / (1 - opacities))
        surfel_map.views = conf.empty_record(len(opacities), device=surfel_map.device)
        return surfel_map

    def add_keyframe(self, rgb: np.ndarray, depth: np.ndarray, intrinsics: Intrinsics, rotation: np.ndarray,
                     position: np.ndarray) -> Keyframe:
        """Keep a frame (at the training resolution) for ``refine`` without spawning or optimising."""
        frame = self.keyframe(rgb, depth, intrinsics, rotation, position)
        self.keyframes.append(frame)
        self._errors.append(1.0)
        return frame

    def frame_loss(self, frame: Keyframe) -> float:
        """The mapping loss of one frame (colour L1, depth L1, normals) without a gradient."""
        with torch.no_grad():
            return float(self._frame_loss(frame))

    def refine(self, iterations: int, *, progress: Callable[[float], None] = lambda loss: None) -> float:
        """``iterations`` Adam steps on the keyframes, one frame a step, each pass in a new shuffled order.

        Offline refinement (``asr_map_refine``): every frame of an episode, as often as the
        workstation's time allows, where mapping on the robot could afford a few steps per
        frame. Returns the last step's loss; ``progress`` gets each step's.
        """
        if not len(self) or not self.keyframes:
            return 0.0
        order: list[int] = []
        loss = torch.zeros(())
        with self._training() as optimiser:
            for _ in range(iterations):
                if not order:
                    order = list(self._rng.permutation(len(self.keyframes)))
                optimiser.zero_grad()
                loss = self._frame_loss(self.keyframes[order.pop()])
                loss.backward()
                optimiser.step()
                progress(float(loss.detach()))
        return float(loss.detach())

    @contextmanager
    def _training(self) -> Iterator[torch.optim.Adam]:
        """The trained fields require gradients while the block runs; it gets a fresh Adam over them."""
        # Fused Adam: on the CPU the per-tensor loop took 52 ms a step for 41 000 surfels (fused 7 ms).
        c = self.config
        fields = [self.means, self.quaternions, self.log_scales, self.colours, self.opacity_logits]
        for field in fields:
            field.requires_grad_(True)
        try:
            yield torch.optim.Adam([
                {'params': [self.means], 'lr': c.lr_means}, {'params': [self.quaternions], 'lr': c.lr_rotations},
                {'params': [self.log_scales], 'lr': c.lr_scales}, {'params': [self.colours], 'lr': c.lr_colours},
                {'params': [self.opacity_logits], 'lr': c.lr_opacities},
            ], fused=True)
        finally:
            for field in fields:
                field.requires_grad_(False)

    def surfels(self) -> Surfels:
        """The current surfels, differentiable in the trained fields."""
        scales = torch.exp(self.log_scales).clamp(max=self.config.max_scale)
        return Surfels(self.means, self.quaternions, scales, self.colours.clamp(0, 1),
                       torch.sigmoid(self.opacity_logits), conf.confidence(self.views))

    def render(self, camera: Camera) -> Render:
        return rasterize(self.surfels(), camera, backend=self.config.backend)

    def add_frame(self, rgb: np.ndarray, depth: np.ndarray, intrinsics: Intrinsics,
                  rotation: np.ndarray, position: np.ndarray) -> FrameStats:
        """Integrate one RGB-D frame (uint8 RGB, metres) taken with ``intrinsics`` from a camera pose."""
        frame = self.keyframe(rgb, depth, intrinsics, rotation, position)
        spawned = self._spawn(frame)
        self.keyframes.append(frame)
        self._errors.append(1.0)
        loss = self._optimise()
        self._update_confidence(frame)
        pruned = self._prune() if len(self.keyframes) % self.config.prune_every == 0 else 0
        return FrameStats(spawned, pruned, len(self), loss)

    def keyframe(self, rgb, depth, intrinsics, rotation, position) -> Keyframe:
        """A frame at the training resolution, never above the frame's own, with its depth normals."""
        width, height = self.training_size(rgb.shape[1], rgb.shape[0])
        small_rgb = cv2.resize(rgb, (width, height), interpolation=cv2.INTER_AREA)
        # Depth is sampled, not averaged (no mixed depths at edges), at the source pixel under each
        # training pixel's centre, which is where the scaled intrinsics put it.
        rows = np.minimum(((np.arange(height) + 0.5) * depth.shape[0] / height).astype(int), depth.shape[0] - 1)
        cols = np.minimum(((np.arange(width) + 0.5) * depth.shape[1] / width).astype(int), depth.shape[1] - 1)
        small_depth = np.ascontiguousarray(depth.astype(np.float32)[np.ix_(rows, cols)])
        camera = training_camera(intrinsics, (width, height), rotation, position, device=self.device)
        depth_t = torch.as_tensor(small_depth, device=self.device)
        normals = depth_normals(back_project(depth_t, camera)) * (depth_t > 0)[..., None]
        return Keyframe(torch.as_tensor(small_rgb, device=self.device).float() / 255.0, depth_t, normals, camera)

    def training_size(self, width: int, height: int) -> tuple[int, int]:
        """The training image size for frames of ``width`` x ``height``: the configured one, never upsampled."""
        c = self.config
        return min(c.train_width, width), min(c.train_height, height)

    def _spawn(self, frame: Keyframe) -> int:
        c = self.config
        valid = frame.depth > 0
        if len(self):
            with torch.no_grad():
                r = self.render(frame.camera)
            rendered_depth = r.depth / r.opacity.clamp(min=1e-6)
            unexplained = (r.opacity < c.spawn_opacity) | \
                          ((r.colour - frame.rgb).abs().mean(-1) > c.spawn_rgb_error) | \
                          (frame.depth < rendered_depth * (1 - c.spawn_ahead))
            valid &= unexplained
        if not valid.any():
            return 0
        points = back_project(frame.depth, frame.camera)[valid] @ frame.camera.rotation.T + frame.camera.position
        normals = frame.normals[valid] @ frame.camera.rotation.T
        footprints = frame.depth[valid] / frame.camera.fx  # a training pixel's width on the surface
        cells = torch.floor(points / c.spawn_spacing).to(torch.int64)
        _, first = np.unique(cells.cpu().numpy(), axis=0, return_index=True)
        keep = torch.as_tensor(np.sort(first), device=self.device)
        points, normals, colours, footprints = points[keep], normals[keep], frame.rgb[valid][keep], footprints[keep]
        ok = normals.norm(dim=1) > 0.5
        points, normals, colours, footprints = points[ok], normals[ok], colours[ok], footprints[ok]
        n = len(points)
        self.means = torch.cat([self.means.detach(), points])
        self.colours = torch.cat([self.colours.detach(), colours])
        self.quaternions = torch.cat([self.quaternions.detach(), quaternions_from_normals(normals)])
        # Neighbours lie a spacing or a pixel's footprint apart, whichever is wider: a scale of
        # c.spawn_scale times that closes the gaps between them (a smaller one lets walls show through).
        scales = torch.log(c.spawn_scale * footprints.clamp(min=c.spawn_spacing).clamp(max=c.max_scale / c.spawn_scale))
        self.log_scales = torch.cat([self.log_scales.detach(), scales[:, None].expand(n, 2)])
        logit = float(np.log(c.initial_opacity / (1 - c.initial_opacity)))
        self.opacity_logits = torch.cat([self.opacity_logits.detach(), torch.full((n,), logit, device=self.device)])
        self.views = conf.concatenate(self.views, conf.empty_record(n, device=self.device))
        return n

    def _frame_loss(self, frame: Keyframe) -> torch.Tensor:
        c = self.config
        r = self.render(frame.camera)
        valid = frame.depth > 0
        if not valid.any():
            return (r.colour * 0).sum()
        # Colour counts where depth is valid only: the sensor may blank colour outside its
        # depth range, and a black pixel there says nothing about the surface.
        colour = (r.colour - frame.rgb).abs()[valid].mean()
        depth = (r.depth - frame.depth * r.opacity)[valid].abs().mean()
        normal = r.normal / r.normal.norm(dim=-1, keepdim=True).clamp(min=1e-6)
        cosine = (normal * frame.normals).sum(-1)  # both in the camera frame
        return colour + c.depth_weight * depth + c.normal_weight * (1 - cosine)[valid].mean()

    def _optimise(self) -> float:
        c = self.config
        if not len(self):
            return 0.0
        total = 0.0
        newest = len(self.keyframes) - 1
        with self._training() as optimiser:
            for _ in range(c.iterations):
                picks = [newest] + self._history(c.history)
                optimiser.zero_grad()
                losses = [self._frame_loss(self.keyframes[k]) for k in picks]
                loss = torch.stack(losses).mean()
                loss.backward()
                optimiser.step()
                for k, value in zip(picks, losses):
                    self._errors[k] = float(value.detach())
                total = float(loss.detach())
        return total

    def _history(self, count: int) -> list[int]:
        older = len(self.keyframes) - 1
        if older <= 0 or count <= 0:
            return []
        errors = np.array(self._errors[:older]) + 1e-6
        return list(self._rng.choice(older, size=min(count, older), replace=False, p=errors / errors.sum()))

    def _update_confidence(self, frame: Keyframe) -> None:
        """A surfel is seen when it projects into the frame in front of (or on) the observed surface."""
        with torch.no_grad():
            cam = frame.camera
            p = (self.means - cam.position) @ cam.rotation
            u = torch.round(cam.fx * p[:, 0] / p[:, 2].clamp(min=1e-6) + cam.cx).long()
            v = torch.round(cam.fy * p[:, 1] / p[:, 2].clamp(min=1e-6) + cam.cy).long()
            inside = (p[:, 2] > 0) & (u >= 0) & (u < cam.width) & (v >= 0) & (v < cam.height)
            observed = torch.zeros_like(p[:, 2])
            observed[inside] = frame.depth[v[inside], u[inside]]
            seen = inside & (observed > 0) & (p[:, 2] <= observed + 2 * self.config.spawn_spacing)
            normals = quaternion_matrices(self.quaternions)[:, :, 2]
            self.views = conf.add_view(self.views, means=self.means, normals=normals, camera_position=cam.position,
                                       seen=seen.float(), d_max=self.config.depth_max)

    def _prune(self) -> int:
        keep = torch.sigmoid(self.opacity_logits) >= self.config.prune_opacity
        removed = int((~keep).sum())
        if removed:
            self.means, self.colours = self.means[keep], self.colours[keep]
            self.quaternions, self.log_scales = self.quaternions[keep], self.log_scales[keep]
            self.opacity_logits = self.opacity_logits[keep]
            self.views = conf.select(self.views, keep)
        return removed
