"""LPIPS (Zhang et al. 2018, AlexNet variant) from weights the user supplies; nothing is downloaded.

LPIPS needs two files that no package ships offline: the AlexNet trunk (torchvision's
``alexnet`` state dict, keys ``features.N.weight``) and the linear heads (the lpips
package's ``alex.pth``, keys ``linK.model.1.weight``). Without both, LPIPS is not
computed, never estimated. The network follows the published definition: scale the
[-1, 1] input, take the five ReLU outputs, unit-normalise each over channels, weight
the squared differences with the heads and average over space, summed over layers.
"""

from __future__ import annotations

from pathlib import Path

import torch
from torch import nn

from asr_common.errors import DataFileError

_SHIFT = (-0.030, -0.088, -0.188)
_SCALE = (0.458, 0.448, 0.450)
# (torchvision index, in, out, kernel, stride, padding); a max-pool (3, 2) precedes layers 3 and 6.
_CONVS = ((0, 3, 64, 11, 4, 2), (3, 64, 192, 5, 1, 2), (6, 192, 384, 3, 1, 1), (8, 384, 256, 3, 1, 1),
          (10, 256, 256, 3, 1, 1))


class Lpips(nn.Module):
    """Learned perceptual distance of image pairs in [0, 1], (B, H, W, 3)."""

    def __init__(self) -> None:
        super().__init__()
        self.convs = nn.ModuleList(nn.Conv2d(i, o, k, stride=s, padding=p) for _, i, o, k, s, p in _CONVS)
        self.heads = nn.ModuleList(nn.Conv2d(o, 1, 1, bias=False) for *_, o, _k, _s, _p in _CONVS)
        self.register_buffer('shift', torch.tensor(_SHIFT).view(1, 3, 1, 1))
        self.register_buffer('scale', torch.tensor(_SCALE).view(1, 3, 1, 1))

    @classmethod
    def from_files(cls, trunk: Path | str, heads: Path | str) -> Lpips:
        """Load the AlexNet trunk and the linear heads; a missing or mismatched file is a DataFileError."""
        model = cls()
        state = {}
        for k, (index, *_rest) in enumerate(_CONVS):
            state[f'convs.{k}.weight'] = (trunk, f'features.{index}.weight')
            state[f'convs.{k}.bias'] = (trunk, f'features.{index}.bias')
            state[f'heads.{k}.weight'] = (heads, f'lin{k}.model.1.weight')
        loaded = {path: _load(path) for path in (trunk, heads)}
        try:
            values = {name: loaded[path][key] for name, (path, key) in state.items()}
            model.load_state_dict({**values, 'shift': model.shift, 'scale': model.scale})
        except KeyError as exc:
            raise DataFileError(f'LPIPS weights lack {exc}: '
                                'give the torchvision AlexNet and lpips alex.pth files.') from None
        except RuntimeError as exc:
            raise DataFileError(f'LPIPS weights do not fit AlexNet: {str(exc).splitlines()[0]}') from None
        return model.eval()

    def forward(self, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
        """Distance per pair (B,)."""
        total = torch.zeros(len(a), device=a.device)
        x, y = (self._scaled(t) for t in (a, b))
        for k, (conv, head) in enumerate(zip(self.convs, self.heads)):
            if k in (1, 2):
                x, y = nn.functional.max_pool2d(x, 3, 2), nn.functional.max_pool2d(y, 3, 2)
            x, y = torch.relu(conv(x)), torch.relu(conv(y))
            difference = (_unit(x) - _unit(y)) ** 2
            total = total + head(difference).mean((1, 2, 3))
        return total

    def _scaled(self, images: torch.Tensor) -> torch.Tensor:
        return ((images.permute(0, 3, 1, 2).float() * 2 - 1) - self.shift) / self.scale


def _unit(features: torch.Tensor) -> torch.Tensor:
    return features / (features.pow(2).sum(1, keepdim=True).sqrt() + 1e-10)


def _load(path: Path | str) -> dict[str, torch.Tensor]:
    try:
        state = torch.load(path, map_location='cpu', weights_only=True)
    except FileNotFoundError:
        raise DataFileError(f"LPIPS weights '{path}' do not exist.") from None
    except Exception as exc:  # torch raises many kinds for a file that is not a state dict
        raise DataFileError(f"LPIPS weights '{path}' are not a PyTorch state dict ({type(exc).__name__}).") from None
    if not isinstance(state, dict):
        raise DataFileError(f"LPIPS weights '{path}' are not a PyTorch state dict.")
    return state
