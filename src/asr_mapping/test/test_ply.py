"""3DGS PLY round trip and refusal of other files."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from asr_common.errors import DataFileError
from asr_mapping.ply import read_ply, write_ply
from asr_mapping.rasterizer import Surfels


def test_round_trip_keeps_every_trained_field(tmp_path: Path) -> None:
    g = torch.Generator().manual_seed(0)
    n = 50
    surfels = Surfels(torch.randn(n, 3, generator=g),
                      torch.nn.functional.normalize(torch.randn(n, 4, generator=g), dim=1),
                      torch.rand(n, 2, generator=g) * 0.04 + 0.01, torch.rand(n, 3, generator=g),
                      torch.rand(n, generator=g) * 0.9 + 0.05, torch.rand(n, generator=g))
    path = write_ply(surfels, tmp_path / 'map.ply')
    assert path.read_bytes().startswith(b'ply\nformat binary_little_endian 1.0\nelement vertex 50\n')
    back = read_ply(path)
    for name in ('means', 'scales', 'colours', 'opacities'):
        assert torch.allclose(getattr(back, name), getattr(surfels, name), atol=1e-5), name
    same_rotation = torch.minimum((back.quaternions - surfels.quaternions).abs().amax(1),
                                  (back.quaternions + surfels.quaternions).abs().amax(1))
    assert same_rotation.max() < 1e-5


def test_other_files_are_refused_in_one_sentence(tmp_path: Path) -> None:
    (tmp_path / 'text.ply').write_text('ply\nformat ascii 1.0\nelement vertex 0\nend_header\n')
    with pytest.raises(DataFileError, match='is not a binary 3DGS PLY'):
        read_ply(tmp_path / 'text.ply')
    with pytest.raises(DataFileError, match='Cannot read map'):
        read_ply(tmp_path / 'missing.ply')
