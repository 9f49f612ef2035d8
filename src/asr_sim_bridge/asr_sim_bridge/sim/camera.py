"""Ray-cast RGB-D camera (Open3D RaycastingScene) with the paper's and the Azure Kinect's settings."""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
import open3d as o3d

from asr_common.geometry import Intrinsics, pinhole

if TYPE_CHECKING:
    from asr_common.geometry import Pose
    from asr_sim_bridge.sim.scene import Scene


class CameraModel(NamedTuple):
    """Image size, intrinsics, depth range and colour encoding of one camera profile."""

    name: str
    intrinsics: Intrinsics
    depth_min: float
    depth_max: float
    colour_encoding: str  # 'rgb8' or 'bgra8'


def sim_camera(*, width: int = 512, height: int = 512) -> CameraModel:
    """The paper's simulation camera: 60x60 degrees, depth 0.3 to 4 m (512x512 by default)."""
    return CameraModel('sim', pinhole(width=width, height=height, hfov_deg=60.0, vfov_deg=60.0), 0.3, 4.0, 'rgb8')


def azure_kinect_720p() -> CameraModel:
    """Azure Kinect 720P colour with depth registered to it (depth_to_rgb), NFOV depth range."""
    fx = 640.0 / np.tan(np.radians(45.0))  # 90 degrees across 1280 pixels; 59 degrees across 720
    k = Intrinsics(1280, 720, fx, fx, 639.5, 359.5)
    return CameraModel('azure_kinect', k, 0.5, 3.86, 'bgra8')


CAMERA_PROFILES = {'sim': sim_camera, 'azure_kinect': azure_kinect_720p}


class DepthNoise(NamedTuple):
    """Axial Gaussian noise sigma = base + quadratic * z^2 (metres) and a share of dropped pixels."""

    base: float = 0.0015
    quadratic: float = 0.0019
    dropout: float = 0.002

    def apply(self, depth: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        valid = depth > 0
        noisy = depth + rng.standard_normal(depth.shape).astype(np.float32) * (self.base + self.quadratic * depth**2)
        noisy[rng.random(depth.shape) < self.dropout] = 0.0
        noisy[~valid] = 0.0
        return noisy.astype(np.float32)


class RgbdFrame(NamedTuple):
    """Colour (H, W, 3) uint8 RGB and depth (H, W) float32 metres along the optical axis, 0 = invalid."""

    rgb: np.ndarray
    depth: np.ndarray


def pixel_rays(intrinsics: Intrinsics) -> np.ndarray:
    """Optical-frame ray directions (H*W, 3) with unit z, so that hit distance = depth."""
    u, v = np.meshgrid(np.arange(intrinsics.width), np.arange(intrinsics.height))
    x = (u - intrinsics.cx) / intrinsics.fx
    y = (v - intrinsics.cy) / intrinsics.fy
    return np.stack([x, y, np.ones_like(x)], axis=-1).reshape(-1, 3).astype(np.float32)


class RgbdCamera:
    """Renders colour and depth of a scene from camera poses.

    After Open3D's ray cast, each pixel's colour and depth are worked out in chunks that stay in
    the CPU's cache; every pixel's arithmetic is the same as on whole images, so the frames are too.
    """

    CHUNK = 16_384  # pixels: a chunk's arrays (points, indices, colours) fit a core's L2 cache

    def __init__(self, scene: Scene, model: CameraModel, *, noise: DepthNoise | None = None, seed: int = 0) -> None:
        self.scene = scene
        self.model = model
        self._raycaster = scene.raycasting_scene()
        self._rays = pixel_rays(model.intrinsics)
        self._buffer = np.empty((len(self._rays), 6), dtype=np.float32)  # origins | directions, reused
        self._origin: np.ndarray | None = None  # the origin the buffer holds
        self.cast_seconds = 0.0  # the last frame's ray cast (benchmarks)
        self._noise = noise
        self._rng = np.random.default_rng(seed)

    def render(self, pose: Pose) -> RgbdFrame:
        """The frame seen from ``pose``; pixels outside the depth range are invalid (0, black)."""
        k = self.model.intrinsics
        origin = pose.position.astype(np.float32)
        if self._origin is None or not np.array_equal(origin, self._origin):  # a turn on the spot keeps it
            self._buffer[:, :3] = self._origin = origin
        directions = self._rays @ pose.rotation.T.astype(np.float32)
        self._buffer[:, 3:] = directions
        cast_start = time.perf_counter()
        hits = {name: value.numpy() for name, value in
                self._raycaster.cast_rays(o3d.core.Tensor.from_numpy(self._buffer)).items()}
        self.cast_seconds = time.perf_counter() - cast_start
        rgb = np.empty((len(self._rays), 3), np.uint8)
        depth = np.empty(len(self._rays), np.float32)
        for first in range(0, len(self._rays), self.CHUNK):
            self._shade(slice(first, first + self.CHUNK), hits=hits, directions=directions, origin=origin, rgb=rgb,
                        depth=depth)
        depth = depth.reshape(k.height, k.width)
        if self._noise is not None:
            depth = self._noise.apply(depth, self._rng)
        return RgbdFrame(rgb.reshape(k.height, k.width, 3), depth)

    def _shade(self, part: slice, *, hits: dict[str, np.ndarray], directions: np.ndarray, origin: np.ndarray,
               rgb: np.ndarray, depth: np.ndarray) -> None:
        """Colour and depth of the pixels ``part`` from their ray-cast hits."""
        reach = hits['t_hit'][part]
        valid = (reach >= self.model.depth_min) & (reach <= self.model.depth_max)
        # Colour every pixel (misses clamped to triangle 0) rather than gather the valid ones:
        # indoors nearly every ray hits, and the gathers cost more than they save.
        triangles = np.where(valid, hits['primitive_ids'][part], 0).astype(np.intp)
        reach = np.where(valid, reach, np.float32(0.0))
        points = directions[part] * reach[:, None]
        points += origin
        colour = self.scene.colour(triangles, hits['primitive_uvs'][part], points, hits['primitive_normals'][part])
        rgb[part] = colour if colour.dtype == np.uint8 else np.round(255.0 * colour).astype(np.uint8)
        rgb[part][~valid] = 0
        depth[part] = reach
