"""What the frames themselves saw: the share of the observable surface their depth points reach.

This measures exploration apart from mapping. A policy's frames bound what any map made
from them can hold; the map's completeness then says how much of that the mapper kept.
Each frame's depth is ray-cast from the simulated scene at ``size`` x ``size`` (the sim
camera's 60x60 degrees and 0.3-4 m range) and back-projected; a surface point counts as
covered once some frame's point lies within ``threshold`` of it, as completeness counts.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.spatial import cKDTree

from asr_common.geometry import Intrinsics, Pose
from asr_mapping.voxels import pixel_points
from asr_sim_bridge.sim.camera import RgbdCamera, sim_camera
from asr_sim_bridge.sim.scene import Scene


class Coverage(NamedTuple):
    """Per frame, the share of the observable surface covered so far, and the share that frame added."""

    curve: np.ndarray  # (F,) non-decreasing, in [0, 1]
    added: np.ndarray  # (F,) the step of the curve at each frame

    @property
    def final(self) -> float:
        return float(self.curve[-1]) if len(self.curve) else 0.0

    def at(self, frames: int) -> float:
        """The coverage after the first ``frames`` frames (every frame of a shorter episode)."""
        if frames < 1:
            raise ValueError(f'frames must be at least 1, not {frames}')
        return float(self.curve[min(frames, len(self.curve)) - 1]) if len(self.curve) else 0.0

    def adding_share(self, *, minimum: float = 0.001) -> float:
        """The share of frames that added at least ``minimum`` of the observable surface."""
        return float((self.added >= minimum).mean()) if len(self.added) else 0.0


def path_to_share(coverage: Coverage, positions: np.ndarray, *, share: float) -> float | None:
    """The distance along the frames' positions (N, 3) to the first frame whose coverage reaches ``share``; None
    when no frame does. Where two methods' episodes both reach it, their paths compare at equal coverage."""
    reached = np.flatnonzero(coverage.curve >= share)
    if not len(reached):
        return None
    steps = np.linalg.norm(np.diff(np.asarray(positions, float).reshape(-1, 3), axis=0), axis=1)
    return float(steps[:reached[0]].sum())


def depth_points(depth: np.ndarray, pose: Pose, intrinsics: Intrinsics) -> np.ndarray:
    """World points (N, 3) of a depth image's valid pixels (metres along the optical axis, 0 = none)."""
    rows, cols = np.nonzero(depth > 0)
    return pixel_points(depth, intrinsics, pose.rotation, pose.position, rows, cols)


def frames_coverage(scene: Scene, poses: list[Pose], *, size: int = 128, threshold: float = 0.05,
                    surface_points: int = 100_000) -> Coverage:
    """The coverage curve of the frames taken at ``poses`` (camera optical frames), in their order."""
    model = sim_camera(width=size, height=size)
    k, camera = model.intrinsics, RgbdCamera(scene, model)
    surface = scene.observable_surface_points(surface_points)
    first_seen = np.full(len(surface), len(poses))
    open_points = np.arange(len(surface))
    for index, pose in enumerate(poses):
        points = depth_points(camera.render(pose).depth, pose, k)
        if not len(points) or not len(open_points):
            continue
        near = cKDTree(points).query(surface[open_points], distance_upper_bound=threshold)[0] <= threshold
        first_seen[open_points[near]] = index
        open_points = open_points[~near]
    counts = np.bincount(first_seen, minlength=len(poses) + 1)[:len(poses)]
    added = counts / max(len(surface), 1)
    return Coverage(np.cumsum(added), added)
