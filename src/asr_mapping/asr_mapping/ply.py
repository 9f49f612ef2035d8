"""Surfels as a standard 3DGS PLY (what common splat viewers open) and back.

Per vertex: x y z, nx ny nz, f_dc_0..2 (degree-0 spherical harmonics), opacity
(logit), scale_0..2 (log; the surfel's third axis gets a tiny scale), rot_0..3
(w x y z). Binary little-endian.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from asr_common.errors import DataFileError
from asr_mapping.rasterizer import Surfels, quaternion_matrices

SH_C0 = 0.28209479177387814
FLAT_SCALE = 1e-4  # metres: the thickness written for a surfel's normal axis
FIELDS = ['x', 'y', 'z', 'nx', 'ny', 'nz', 'f_dc_0', 'f_dc_1', 'f_dc_2', 'opacity',
          'scale_0', 'scale_1', 'scale_2', 'rot_0', 'rot_1', 'rot_2', 'rot_3']


def write_ply(surfels: Surfels, path: Path | str) -> Path:
    """Write ``surfels`` to ``path`` as a 3DGS PLY."""
    path = Path(path)
    with torch.no_grad():
        q = torch.nn.functional.normalize(surfels.quaternions, dim=1)
        normals = quaternion_matrices(q)[:, :, 2]
        opacity = surfels.opacities.clamp(1e-6, 1 - 1e-6)
        columns = [
            surfels.means, normals, (surfels.colours - 0.5) / SH_C0, torch.log(opacity / (1 - opacity))[:, None],
            torch.log(surfels.scales), torch.full_like(surfels.scales[:, :1], np.log(FLAT_SCALE)), q,
        ]
        widths = (3, 3, 3, 1, 2, 1, 4)  # an empty map still has the 17 columns (reshape cannot infer them from 0 rows)
        data = torch.cat([c.reshape(len(q), w).float() for c, w in zip(columns, widths)], 1).cpu().numpy().astype('<f4')
    header = 'ply\nformat binary_little_endian 1.0\n' + f'element vertex {len(data)}\n'
    header += ''.join(f'property float {name}\n' for name in FIELDS) + 'end_header\n'
    with path.open('wb') as out:
        out.write(header.encode('ascii'))
        out.write(data.tobytes())
    return path


def read_ply(path: Path | str) -> Surfels:
    """Read a 3DGS PLY written by ``write_ply`` (confidences are not stored: all zero)."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise DataFileError(f"Cannot read map '{path}': {exc.strerror}.") from None
    end = raw.find(b'end_header\n')
    header = raw[:end].decode('ascii', errors='replace').splitlines() if end > 0 else []
    names = [line.split()[-1] for line in header if line.startswith('property float')]
    counts = [int(line.split()[-1]) for line in header if line.startswith('element vertex')]
    if not header or header[0] != 'ply' or 'format binary_little_endian 1.0' not in header or not counts \
            or not set(FIELDS) <= set(names) or len(names) * 4 * counts[0] != len(raw) - end - len(b'end_header\n'):
        raise DataFileError(f"'{path}' is not a binary 3DGS PLY with the fields {', '.join(FIELDS)}.")
    data = np.frombuffer(raw[end + len(b'end_header\n'):], dtype='<f4').reshape(counts[0], len(names))
    column = {name: torch.as_tensor(data[:, i].copy()) for i, name in enumerate(names)}

    def stack(*keys: str) -> torch.Tensor:
        return torch.stack([column[k] for k in keys], 1)

    return Surfels(
        means=stack('x', 'y', 'z'), quaternions=stack('rot_0', 'rot_1', 'rot_2', 'rot_3'),
        scales=torch.exp(stack('scale_0', 'scale_1')),
        colours=(stack('f_dc_0', 'f_dc_1', 'f_dc_2') * SH_C0 + 0.5).clamp(0, 1),
        opacities=torch.sigmoid(column['opacity']), confidences=torch.zeros(counts[0]),
    )
