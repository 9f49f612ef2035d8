"""The codes the mapping node writes into its clouds and the skeleton reads back: voxel states and ROI kinds.

Part of the wire format between two node packages, so they live here rather than in either.
"""

from __future__ import annotations

from enum import IntEnum


class VoxelState(IntEnum):
    """What the map knows about a voxel: the occupancy and free-space clouds carry the centres of the occupied and the
    free voxels, from which the skeleton rebuilds the grid of these states."""

    UNKNOWN = 0
    FREE = 1
    OCCUPIED = 2


class RoiKind(IntEnum):
    """Why a voxel is a region of interest (the ``kind`` field of the ROI cloud)."""

    FRONTIER = 0
    LOW_CONFIDENCE = 1
