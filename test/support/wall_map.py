"""The map clouds of a wall 2.1 m in front of one frame, as the mapping node publishes them (no Gaussians)."""

from __future__ import annotations

import numpy as np
import torch
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header

from asr_common.geometry import Intrinsics
from asr_mapping.clouds import map_clouds
from asr_mapping.map_messages import cloud_msg
from asr_mapping.rasterizer import Surfels
from asr_mapping.voxels import VoxelMap


def wall_clouds(header: Header | None = None) -> dict[str, PointCloud2]:
    """Every cloud of the mapped wall (the Gaussians one empty), stamped with ``header``."""
    voxels = VoxelMap()
    look_x = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    voxels.integrate(np.full((64, 64), 2.1, np.float32),
                     Intrinsics(width=64, height=64, fx=50.0, fy=50.0, cx=31.5, cy=31.5), look_x,
                     np.array([0.15, 0.15, 1.05]))
    no_surfels = Surfels(torch.zeros(0, 3), torch.zeros(0, 4), torch.zeros(0, 2), torch.zeros(0, 3), torch.zeros(0),
                         torch.zeros(0))
    clouds = map_clouds(voxels, no_surfels).clouds
    return {name: cloud_msg(cloud, header or Header(frame_id='map')) for name, cloud in clouds.items()}
