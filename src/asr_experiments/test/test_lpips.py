"""LPIPS from user-supplied weight files: the published layout loads, the distance behaves, bad files are refused."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from asr_common.errors import DataFileError
from asr_experiments.lpips import Lpips

CONVS = ((0, 3, 64, 11), (3, 64, 192, 5), (6, 192, 384, 3), (8, 384, 256, 3), (10, 256, 256, 3))


def weight_files(folder: Path, *, seed: int = 0) -> tuple[Path, Path]:
    """Random weights in torchvision's AlexNet and lpips' alex.pth layouts (heads are non-negative, as trained)."""
    g = torch.Generator().manual_seed(seed)
    trunk = {}
    heads = {}
    for k, (index, cin, cout, size) in enumerate(CONVS):
        trunk[f'features.{index}.weight'] = (torch.randn(cout, cin, size, size, generator=g) *
                                             (2 / (cin * size * size)) ** 0.5)
        trunk[f'features.{index}.bias'] = torch.zeros(cout)
        heads[f'lin{k}.model.1.weight'] = torch.rand(1, cout, 1, 1, generator=g)
    trunk['classifier.1.weight'] = torch.zeros(2, 2)  # the rest of torchvision's file is ignored
    torch.save(trunk, folder / 'alexnet.pth')
    torch.save(heads, folder / 'alex.pth')
    return folder / 'alexnet.pth', folder / 'alex.pth'


def test_identical_images_are_at_zero_and_different_ones_are_not(tmp_path: Path) -> None:
    lpips = Lpips.from_files(*weight_files(tmp_path))
    g = torch.Generator().manual_seed(1)
    a = torch.rand(2, 64, 64, 3, generator=g)
    noisy = (a + 0.3 * torch.randn(a.shape, generator=g)).clamp(0, 1)
    with torch.no_grad():
        same, near, far = lpips(a, a), lpips(a, (a + 0.02).clamp(0, 1)), lpips(a, noisy)
    assert torch.all(same.abs() < 1e-6)
    assert torch.all(near > 0) and torch.all(far > near)


def test_missing_or_wrong_weights_are_one_clear_error(tmp_path: Path) -> None:
    trunk, heads = weight_files(tmp_path)
    with pytest.raises(DataFileError, match='lack'):
        Lpips.from_files(heads, heads)  # the heads file has no AlexNet trunk
    with pytest.raises(DataFileError, match='do not exist'):
        Lpips.from_files(tmp_path / 'missing.pth', heads)
    (tmp_path / 'text.pth').write_text('not a checkpoint')
    with pytest.raises(DataFileError, match='not a PyTorch state dict'):
        Lpips.from_files(trunk, tmp_path / 'text.pth')
    wrong = torch.load(heads)
    wrong['lin0.model.1.weight'] = torch.ones(1, 32, 1, 1)
    torch.save(wrong, tmp_path / 'wrong.pth')
    with pytest.raises(DataFileError, match='do not fit'):
        Lpips.from_files(trunk, tmp_path / 'wrong.pth')
