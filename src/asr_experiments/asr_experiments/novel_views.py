"""Evaluate a surfel map against a simulated scene's ground truth (the bridge's renderer and mesh)."""

from __future__ import annotations

from collections.abc import Mapping

import cv2
import numpy as np
import open3d as o3d
import torch
from tqdm import tqdm

from asr_common.geometry import Pose
from asr_experiments.lpips import Lpips
from asr_experiments.map_quality import Metrics, completeness_accuracy
from asr_mapping.metrics import depth_mae, psnr, ssim
from asr_mapping.rasterizer import Camera, Surfels, rasterize
from asr_sim_bridge.sim.camera import CameraModel, RgbdCamera, RgbdFrame, sim_camera
from asr_sim_bridge.sim.scene import Scene

TEST_VIEW_SIZE = 512  # the simulation camera's frames: maps are judged at the sensor's size


def evaluate(surfels: Surfels, scene: Scene, views: list[Pose], **options) -> Metrics:
    """One map's metrics (``evaluate_maps`` with one map)."""
    return evaluate_maps({'map': surfels}, scene, views, **options)['map']


def evaluate_maps(maps: Mapping[str, Surfels], scene: Scene, views: list[Pose], *, width: int = TEST_VIEW_SIZE,
                  height: int = TEST_VIEW_SIZE, surface_points: int = 100_000, threshold: float = 0.05,
                  supersample: int = 4, lpips: Lpips | None = None, progress: bool = False) -> dict[str, Metrics]:
    """Each map's image metrics averaged over ``views`` at width x height (sim camera, 60x60 degrees), and its
    geometry metrics; every map is scored against the same true images, rendered once.

    The true images are rendered ``supersample`` times larger and area-averaged, as a
    camera's pixels integrate light (and as the mapper downsizes its frames); the true
    depth is sampled at each pixel's centre, as the mapper samples its depth. LPIPS is
    computed only with a network made from the user's weights.
    """
    model = sim_camera(width=width, height=height)
    truth_camera = TrueViews(scene, width=width, height=height, supersample=supersample)
    scores: dict[str, list[tuple[float, float, float, float | None]]] = {name: [] for name in maps}
    for pose in tqdm(views, desc='test views', unit='view', disable=not progress):
        truth = truth_camera.render(pose)
        reference = truth.rgb.astype(np.float64) / 255.0
        for name, surfels in maps.items():
            colour, depth = _rendered(surfels, model, pose)
            scores[name].append((psnr(colour, reference), ssim(colour, reference), depth_mae(depth, truth.depth),
                                 _distance(lpips, colour, reference)))
    surface = scene.observable_surface_points(surface_points)
    mesh = scene.raycasting_scene()
    return {name: _metrics(scores[name], surfels, mesh, surface, threshold=threshold)
            for name, surfels in maps.items()}


class TrueViews:
    """The scene seen by a camera whose pixels integrate light (sim camera, 60x60 degrees, no depth range)."""

    def __init__(self, scene: Scene, *, width: int, height: int, supersample: int = 4) -> None:
        # No depth range: a real view shows colour near and far, whatever the sensor's depth range.
        model = sim_camera(width=width * supersample, height=height * supersample)._replace(depth_min=0.0,
                                                                                           depth_max=1e3)
        self._camera = RgbdCamera(scene, model)
        self._size, self._factor = (width, height), supersample

    def render(self, pose: Pose) -> RgbdFrame:
        """Colour area-averaged from the larger image; depth at each pixel's centre, as the mapper samples it."""
        frame = self._camera.render(pose)
        rgb = cv2.resize(frame.rgb, self._size, interpolation=cv2.INTER_AREA)
        first = self._factor // 2
        return frame._replace(rgb=rgb, depth=frame.depth[first::self._factor, first::self._factor])


def _rendered(surfels: Surfels, model: CameraModel, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
    """The map's colour and depth (0 where its opacity is under 0.5) seen from ``pose``."""
    k = model.intrinsics
    if not len(surfels.means):
        return np.zeros((k.height, k.width, 3)), np.zeros((k.height, k.width))
    camera = Camera(k.width, k.height, k.fx, k.fy, k.cx, k.cy, torch.as_tensor(pose.rotation, dtype=torch.float32),
                    torch.as_tensor(pose.position, dtype=torch.float32))
    with torch.no_grad():
        render = rasterize(surfels, camera)
    depth = (render.depth / render.opacity.clamp(min=1e-6)).numpy() * (render.opacity.numpy() > 0.5)
    return render.colour.numpy(), depth


def _distance(lpips: Lpips | None, colour: np.ndarray, reference: np.ndarray) -> float | None:
    if lpips is None:
        return None
    with torch.no_grad():
        pair = [torch.as_tensor(np.ascontiguousarray(x))[None] for x in (colour, reference)]
        return float(lpips(*pair)[0])


def _metrics(scores: list, surfels: Surfels, mesh: o3d.t.geometry.RaycastingScene, surface: np.ndarray, *,
             threshold: float) -> Metrics:
    """The means of a map's per-view scores (PSNR capped at 60 dB), with its completeness and accuracy."""
    centres = surfels.means.detach().cpu().numpy()
    completeness, _ = completeness_accuracy(centres, surface, threshold=threshold)
    # Accuracy against the mesh itself: sampled points would count a centre on the surface as far
    # from it wherever the samples are sparser than the threshold.
    distance = mesh.compute_distance(o3d.core.Tensor(centres.astype(np.float32))).numpy()
    accuracy = float((distance <= threshold).mean()) if len(centres) else 0.0
    image = np.array([score[:3] for score in scores])
    distances = [score[3] for score in scores if score[3] is not None]
    return Metrics(float(np.mean(np.minimum(image[:, 0], 60.0))), float(image[:, 1].mean()), float(image[:, 2].mean()),
                   completeness, accuracy, float(np.mean(distances)) if distances else None)


def blank_surfels() -> Surfels:
    """A map with nothing in it, the baseline every map must beat."""
    empty = torch.zeros(0, 3)
    return Surfels(empty, torch.zeros(0, 4), torch.zeros(0, 2), empty, torch.zeros(0), torch.zeros(0))
