"""The Azure Kinect driver's encodings: depth images and the organised points2 cloud, as bytes."""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np

if TYPE_CHECKING:
    from asr_common.geometry import Intrinsics

# x, y, z float32 at 0, 4, 8; packed rgb float32 at 16; 32 bytes per point (as the driver publishes).
POINT_DTYPE = np.dtype({'names': ['x', 'y', 'z', 'rgb'], 'formats': ['<f4', '<f4', '<f4', '<u4'],
                        'offsets': [0, 4, 8, 16], 'itemsize': 32})


class PointField(NamedTuple):
    """One field of a PointCloud2: name, byte offset, datatype (7 = FLOAT32), count."""

    name: str
    offset: int
    datatype: int
    count: int


POINT_FIELDS = (PointField('x', 0, 7, 1), PointField('y', 4, 7, 1), PointField('z', 8, 7, 1),
                PointField('rgb', 16, 7, 1))


def depth_image(depth_m: np.ndarray, encoding: str) -> np.ndarray:
    """Depth in the driver's encoding: 16UC1 millimetres (0 invalid) or 32FC1 metres (NaN invalid)."""
    if encoding == '16UC1':
        return np.round(np.clip(depth_m, 0.0, 65.535) * 1000.0).astype(np.uint16)
    if encoding == '32FC1':
        return np.where(depth_m > 0, depth_m, np.nan).astype(np.float32)
    raise ValueError(f"unsupported depth encoding '{encoding}'; use 16UC1 or 32FC1")


def depth_metres(image: np.ndarray, encoding: str) -> np.ndarray:
    """Metres (0 invalid) from a depth image in either encoding."""
    if encoding == '16UC1':
        return image.astype(np.float32) / 1000.0
    if encoding == '32FC1':
        return np.nan_to_num(image.astype(np.float32), nan=0.0, posinf=0.0, neginf=0.0)
    raise ValueError(f"unsupported depth encoding '{encoding}'; use 16UC1 or 32FC1")


def back_project(depth_m: np.ndarray, intrinsics: Intrinsics) -> np.ndarray:
    """Optical-frame points (H, W, 3) of a depth image; NaN where depth is invalid."""
    h, w = depth_m.shape
    u, v = np.meshgrid(np.arange(w, dtype=np.float32), np.arange(h, dtype=np.float32))
    z = np.where(depth_m > 0, depth_m, np.nan).astype(np.float32)
    return np.stack([(u - intrinsics.cx) / intrinsics.fx * z, (v - intrinsics.cy) / intrinsics.fy * z, z], axis=-1)


def organised_cloud(depth_m: np.ndarray, rgb: np.ndarray, intrinsics: Intrinsics) -> np.ndarray:
    """The points2 payload: an (H, W) structured array with NaN coordinates where depth is invalid."""
    points = back_project(depth_m, intrinsics)
    cloud = np.zeros(depth_m.shape, dtype=POINT_DTYPE)
    cloud['x'], cloud['y'], cloud['z'] = points[..., 0], points[..., 1], points[..., 2]
    r, g, b = (rgb[..., i].astype(np.uint32) for i in range(3))
    cloud['rgb'] = (r << 16) | (g << 8) | b
    return cloud
