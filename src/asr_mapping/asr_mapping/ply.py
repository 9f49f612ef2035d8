"""Surfels as a standard 3DGS PLY (what common splat viewers open) and back; the layout is
``asr_common.splat_ply``'s."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from asr_common.errors import DataFileError
from asr_common.splat_ply import FIELDS, SH_C0, write_splat_ply
from asr_mapping.rasterizer import Surfels


def write_ply(surfels: Surfels, path: Path | str) -> Path:
    """Write ``surfels`` to ``path`` as a 3DGS PLY."""
    with torch.no_grad():
        return write_splat_ply(
            path, means=surfels.means.cpu().numpy(), quaternions=surfels.quaternions.cpu().numpy(),
            scales=surfels.scales.cpu().numpy(), colours=surfels.colours.cpu().numpy(),
            opacities=surfels.opacities.cpu().numpy(),
        )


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
