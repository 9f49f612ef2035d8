"""Gaussian surfels as a standard 3DGS PLY, the file common splat viewers open, from plain arrays.

Per vertex: x y z, nx ny nz (the surfel's normal), f_dc_0..2 (degree-0 spherical harmonics),
opacity (logit), scale_0..2 (log; the surfel's third axis gets a tiny scale), rot_0..3 (w x y z).
Binary little-endian. The mapper's surfels and a bag's Gaussians clouds are written by the same code;
other clouds (occupancy, frontiers, ...) as plain point PLYs of their float fields.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

SH_C0 = 0.28209479177387814
FLAT_SCALE = 1e-4  # metres: the thickness written for a surfel's normal axis
FIELDS = ['x', 'y', 'z', 'nx', 'ny', 'nz', 'f_dc_0', 'f_dc_1', 'f_dc_2', 'opacity',
          'scale_0', 'scale_1', 'scale_2', 'rot_0', 'rot_1', 'rot_2', 'rot_3']


def surfel_normals(quaternions: np.ndarray) -> np.ndarray:
    """The third axis of each unit quaternion's (w, x, y, z) rotation: the surfel's normal, (N, 3)."""
    w, x, y, z = quaternions.T
    return np.stack([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)], axis=1)


def write_splat_ply(path: Path | str, *, means: np.ndarray, quaternions: np.ndarray, scales: np.ndarray,
                    colours: np.ndarray, opacities: np.ndarray) -> Path:
    """Write N surfels (means (N, 3), quaternions (N, 4) w x y z, scales (N, 2) m, colours (N, 3) in [0, 1],
    opacities (N,)) to ``path``."""
    path = Path(path)
    count = len(means)
    q = np.asarray(quaternions, dtype=np.float64).reshape(count, 4)
    q = q / np.maximum(np.linalg.norm(q, axis=1, keepdims=True), 1e-12)
    opacity = np.clip(np.asarray(opacities, dtype=np.float64).reshape(count), 1e-6, 1 - 1e-6)
    columns = [
        np.asarray(means).reshape(count, 3), surfel_normals(q), (np.asarray(colours).reshape(count, 3) - 0.5) / SH_C0,
        np.log(opacity / (1 - opacity))[:, None], np.log(np.asarray(scales).reshape(count, 2)),
        np.full((count, 1), np.log(FLAT_SCALE)), q,
    ]
    return _write_float_ply(path, FIELDS, np.concatenate(columns, axis=1))


def _write_float_ply(path: Path, names: list[str], table: np.ndarray) -> Path:
    header = 'ply\nformat binary_little_endian 1.0\n' + f'element vertex {len(table)}\n'
    header += ''.join(f'property float {name}\n' for name in names) + 'end_header\n'
    with path.open('wb') as out:
        out.write(header.encode('ascii'))
        out.write(table.astype('<f4').tobytes())
    return path


def write_point_ply(path: Path | str, columns: dict[str, np.ndarray]) -> Path:
    """Write a point cloud's float32 columns (x, y, z first when present) as a binary PLY."""
    names = [n for n in ('x', 'y', 'z') if n in columns] + [n for n in columns if n not in ('x', 'y', 'z')]
    count = len(columns[names[0]]) if names else 0
    table = np.stack([columns[n] for n in names], axis=1) if names else np.zeros((0, 0))
    return _write_float_ply(Path(path), names, table.reshape(count, len(names)))
