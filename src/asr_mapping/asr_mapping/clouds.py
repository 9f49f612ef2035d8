"""Maps as point clouds with named float32 fields (the payload of sensor_msgs/PointCloud2)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

FLOAT32 = 7  # sensor_msgs/PointField datatype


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
