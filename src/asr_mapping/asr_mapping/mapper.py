"""The mapping node's state without ROS: voxel occupancy, surfel map, ROIs, and what is done with them.

The node and the headless runner hold one Mapper each and call the same methods, so a
frame sequence gives the same maps and the same viewpoint scores either way.
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np
import torch

from asr_common.geometry import Intrinsics, Pose
from asr_common.rgbd_frames import Frame
from asr_mapping.clouds import MapClouds, map_clouds
from asr_mapping.fisher import FisherConfig
from asr_mapping.fisher import information_gain as fisher_information_gain
from asr_mapping.ply import write_ply
from asr_mapping.rois import Rois
from asr_mapping.scoring import ScoringConfig, ViewScores, score_viewpoints
from asr_mapping.surfel_map import MapConfig, SurfelMap, training_camera
from asr_mapping.voxels import VoxelMap


class MapperConfig(NamedTuple):
    resolution: float = 0.3
    surfels: MapConfig = MapConfig()
    scoring: ScoringConfig = ScoringConfig()
    device: str = 'auto'  # auto: CUDA when present
    roi_max_views: int = 5  # a low-confidence ROI that this many frames observed is retired
    fisher: FisherConfig = FisherConfig()  # FisherRF's information gain, when a score asks for it


def torch_device(name: str) -> str:
    """'auto' becomes cuda when torch sees a GPU, else cpu; other names pass through."""
    return ('cuda' if torch.cuda.is_available() else 'cpu') if name == 'auto' else name


class Mapper:
    """Integrates frames, gives the map clouds, scores viewpoints and saves the map."""

    def __init__(self, config: MapperConfig = MapperConfig()) -> None:
        self.config = config
        self.device = torch_device(config.device)
        self.voxels = VoxelMap(resolution=config.resolution)
        self.surfels = SurfelMap(config.surfels, device=self.device)
        self.frames = 0
        self.camera: Intrinsics | None = None  # of the latest frame
        self.rois = Rois(np.zeros((0, 3), np.int64), np.zeros((0, 3)), np.zeros(0, np.uint8))

    def integrate(self, frame: Frame) -> None:
        self.voxels.integrate(frame.depth, frame.intrinsics, frame.rotation, frame.position,
                              no_return_range=self.config.scoring.depth_max)
        self.surfels.add_frame(frame.rgb, frame.depth, frame.intrinsics, frame.rotation, frame.position)
        self.frames += 1
        self.camera = frame.intrinsics

    def refine(self, *, steps: int) -> float:
        """``steps`` Adam steps on the keyframes integrated so far (no new frame); the last step's loss."""
        return self.surfels.refine(steps)

    def clouds(self) -> MapClouds:
        """The maps as clouds; the ROI ids of later scores refer to this call's rois cloud."""
        maps = map_clouds(self.voxels, self.surfels.surfels(), roi_max_views=self.config.roi_max_views)
        self.rois = maps.rois
        return maps

    def score(self, poses: list[Pose], *, information_gain: bool = False) -> ViewScores:
        """Scores of candidate poses against the map (call ``clouds`` first, and integrate a frame); with
        ``information_gain`` also FisherRF's, against the keyframes, seeded by the frame count."""
        if self.camera is None:
            raise ValueError('the map holds no frame yet')
        surfels = self.surfels.surfels()
        scores = score_viewpoints(self.voxels, surfels, self.rois, poses, intrinsics=self.camera,
                                  config=self.config.scoring)
        if not information_gain:
            return scores
        scoring = self.config.scoring
        size, dtype = (scoring.width, scoring.height), surfels.means.dtype
        cameras = [(p.rotation, p.position) for p in poses] + [(k.camera.rotation, k.camera.position)
                                                               for k in self.surfels.keyframes]
        at_scoring = [training_camera(self.camera, size, rotation, position, dtype=dtype, device=self.device)
                      for rotation, position in cameras]
        candidates, training = at_scoring[:len(poses)], at_scoring[len(poses):]
        gains = fisher_information_gain(surfels, candidates, training, config=self.config.fisher, seed=self.frames,
                                        backend=scoring.backend)
        return scores._replace(information_gain=gains)

    def save(self, folder: Path) -> list[Path]:
        """map.ply (3DGS layout) and voxels.npz in ``folder``; raises OSError."""
        folder.mkdir(parents=True, exist_ok=True)
        ply = write_ply(self.surfels.surfels(), folder / 'map.ply')
        grid = folder / 'voxels.npz'
        np.savez_compressed(grid, log_odds=self.voxels.log_odds, observed=self.voxels.observed,
                            origin=self.voxels.origin, resolution=self.voxels.resolution)
        return [ply, grid]
