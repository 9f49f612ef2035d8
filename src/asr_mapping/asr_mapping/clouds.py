"""Maps as point clouds with named float32 fields (the payload of sensor_msgs/PointCloud2)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch

from asr_common.map_layout import VoxelState
from asr_mapping.rasterizer import Surfels, quaternion_matrices
from asr_mapping.rois import Rois, regions_of_interest
from asr_mapping.voxels import VoxelMap

FLOAT32 = 7  # sensor_msgs/PointField datatype
GAUSSIAN_ORIENTATION = ('qw', 'qx', 'qy', 'qz')  # the unit quaternion of each surfel, so that a bag's clouds are maps


class Cloud(NamedTuple):
    """An unorganised cloud: field names with byte offsets, point step, count and little-endian bytes."""

    fields: list[tuple[str, int]]
    point_step: int
    count: int
    data: bytes


def pack(columns: dict[str, np.ndarray]) -> Cloud:
    """One float32 field per column, in the given order."""
    names = list(columns)
    count = len(next(iter(columns.values()))) if columns else 0
    table = np.empty((count, len(names)), dtype='<f4')
    for i, name in enumerate(names):
        table[:, i] = columns[name]
    return Cloud([(name, 4 * i) for i, name in enumerate(names)], 4 * len(names), count, table.tobytes())


def unpack(cloud: Cloud) -> dict[str, np.ndarray]:
    """The columns of a cloud made by ``pack``."""
    table = np.frombuffer(cloud.data, dtype='<f4').reshape(cloud.count, cloud.point_step // 4)
    return {name: table[:, offset // 4] for name, offset in cloud.fields}


class MapClouds(NamedTuple):
    """The published maps as clouds, and the counts map_updated reports."""

    clouds: dict[str, Cloud]  # occupancy, free_space, frontiers, rois, gaussians
    num_free: int
    num_occupied: int
    num_frontiers: int
    num_rois: int
    num_gaussians: int
    rois: Rois  # row k is the ROI with id k in the rois cloud


def map_clouds(voxels: VoxelMap, surfels: Surfels, *, roi_max_views: int = 5) -> MapClouds:
    """Occupied and free voxels, frontiers, ROIs (with normals, kind and id) and Gaussians as named-field clouds."""
    states = voxels.states()
    occupied = voxels.centres(np.argwhere(states == VoxelState.OCCUPIED))
    free = voxels.centres(np.argwhere(states == VoxelState.FREE))
    frontiers = voxels.centres(voxels.frontiers())
    with torch.no_grad():
        means, opacities = surfels.means.cpu().numpy(), surfels.opacities.cpu().numpy()
        confidences, colours = surfels.confidences.cpu().numpy(), surfels.colours.cpu().numpy()
        scales = surfels.scales.cpu().numpy()
        quaternions = torch.nn.functional.normalize(surfels.quaternions, dim=1).cpu().numpy().reshape(-1, 4)
        normals = quaternion_matrices(surfels.quaternions).cpu().numpy()[:, :, 2] if len(means) else np.zeros((0, 3))
    rois = regions_of_interest(voxels, means=means, normals=normals, opacities=opacities, confidences=confidences,
                               max_views=roi_max_views)
    roi_centres = voxels.centres(rois.indices)
    clouds = {
        'occupancy': pack(dict(zip('xyz', occupied.T))),
        'free_space': pack(dict(zip('xyz', free.T))),
        'frontiers': pack(dict(zip('xyz', frontiers.T))),
        'rois': pack({**dict(zip('xyz', roi_centres.T)), **dict(zip(('nx', 'ny', 'nz'), rois.normals.T)),
                      'kind': rois.kinds, 'id': np.arange(len(rois.kinds))}),
        'gaussians': pack({**dict(zip('xyz', means.T)), 'opacity': opacities, 'confidence': confidences,
                           **dict(zip('rgb', colours.T)), 'scale_u': scales[:, 0], 'scale_v': scales[:, 1],
                           **dict(zip(GAUSSIAN_ORIENTATION, quaternions.T))}),
    }
    return MapClouds(clouds, len(free), len(occupied), len(frontiers), len(rois.kinds),
                     len(means), rois)
