"""The BEV branch of the paper's network (IV.B.2): a U-Net with self-attention at its bottleneck, and the
cross-attention that injects its features into the node embeddings (eq. 15).

The U-Net has three levels (16, 32, 64 channels; the bottleneck at a quarter of the BEV's side). Its
full-resolution output is projected to the embedding width and average-pooled back to the bottleneck's grid
before it becomes tokens: 256 tokens for a 64-pixel BEV instead of 4096 keeps the cross-attention of a few
hundred nodes cheap. Group norm, not batch norm, so that one graph's output never depends on the rest of its batch.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

LEVELS = (16, 32, 64)  # channels of the U-Net's levels, the last one the bottleneck
POOLING = 2 ** (len(LEVELS) - 1)  # the bottleneck's and the tokens' grid is the BEV's side over this


def _block(inputs: int, outputs: int) -> nn.Sequential:
    """Two 3 x 3 convolutions, each with group norm and SiLU."""
    return nn.Sequential(
        nn.Conv2d(inputs, outputs, 3, padding=1), nn.GroupNorm(4, outputs), nn.SiLU(),
        nn.Conv2d(outputs, outputs, 3, padding=1), nn.GroupNorm(4, outputs), nn.SiLU())


def grid_encoding(side: int, width: int, *, device: torch.device | str = 'cpu') -> torch.Tensor:
    """(side * side, width) fixed 2-D sinusoidal encoding of a row-major grid: half the channels per axis."""
    if width % 4:
        raise ValueError(f'the positional encoding needs a width divisible by 4, got {width}')
    steps = torch.arange(side, dtype=torch.float32, device=device) / side
    # From one cycle over the grid up to the Nyquist rate of its cells.
    exponents = torch.arange(width // 4, dtype=torch.float32, device=device) / max(1, width // 4 - 1)
    frequencies = max(1.0, side / 2) ** exponents
    angles = 2 * math.pi * steps[:, None] * frequencies[None]
    axis = torch.cat([angles.sin(), angles.cos()], 1)  # (side, width / 2)
    rows = axis[:, None, :].expand(side, side, width // 2)
    columns = axis[None, :, :].expand(side, side, width // 2)
    return torch.cat([rows, columns], 2).reshape(side * side, width)


class BevUNet(nn.Module):
    """(B, channels, size, size) BEV -> (B, (size / 4)^2, width) tokens with their positional encoding."""

    def __init__(self, *, channels: int, size: int, width: int, heads: int) -> None:
        super().__init__()
        if size % POOLING or size < POOLING:
            raise ValueError(f'the BEV side must be a positive multiple of {POOLING}, got {size}')
        if LEVELS[-1] % heads:
            raise ValueError(f'{heads} heads do not divide the {LEVELS[-1]} bottleneck channels')
        self.size, self.side = size, size // POOLING
        self.down = nn.ModuleList([_block(a, b) for a, b in zip((channels,) + LEVELS[:-1], LEVELS)])
        self.attention_norm = nn.LayerNorm(LEVELS[-1])
        self.attention = nn.MultiheadAttention(LEVELS[-1], heads, batch_first=True)
        self.up = nn.ModuleList([nn.ConvTranspose2d(LEVELS[i + 1], LEVELS[i], 2, stride=2)
                                 for i in reversed(range(len(LEVELS) - 1))])
        self.merge = nn.ModuleList([_block(2 * LEVELS[i], LEVELS[i]) for i in reversed(range(len(LEVELS) - 1))])
        self.project = nn.Conv2d(LEVELS[0], width, 1)
        self.register_buffer('bottleneck_position', grid_encoding(self.side, LEVELS[-1]), persistent=False)
        self.register_buffer('token_position', grid_encoding(self.side, width), persistent=False)

    def _bottleneck(self, image: torch.Tensor) -> torch.Tensor:
        """Pre-norm multi-head self-attention over the bottleneck's cells, added residually."""
        count, channels, rows, columns = image.shape
        tokens = image.flatten(2).transpose(1, 2)  # (B, rows * columns, channels)
        query = self.attention_norm(tokens + self.bottleneck_position)
        tokens = tokens + self.attention(query, query, self.attention_norm(tokens), need_weights=False)[0]
        return tokens.transpose(1, 2).reshape(count, channels, rows, columns)

    def forward(self, bev: torch.Tensor) -> torch.Tensor:
        skips = []
        image = bev
        for level, block in enumerate(self.down):
            image = block(image if level == 0 else F.max_pool2d(image, 2))
            skips.append(image)
        image = self._bottleneck(skips.pop())
        for up, merge in zip(self.up, self.merge):
            image = merge(torch.cat([up(image), skips.pop()], 1))
        tokens = F.avg_pool2d(self.project(image), POOLING).flatten(2).transpose(1, 2)
        return tokens + self.token_position


class BevInjection(nn.Module):
    """Node embeddings cross-attend to the BEV tokens (query = node, key = value = token), added residually."""

    def __init__(self, *, channels: int, size: int, width: int, heads: int) -> None:
        super().__init__()
        if width % heads:
            raise ValueError(f'{heads} heads do not divide the embedding width {width}')
        self.unet = BevUNet(channels=channels, size=size, width=width, heads=heads)
        self.node_norm = nn.LayerNorm(width)
        self.token_norm = nn.LayerNorm(width)
        self.attention = nn.MultiheadAttention(width, heads, batch_first=True)

    def forward(self, nodes: torch.Tensor, bev: torch.Tensor) -> torch.Tensor:
        """(B, N, d) embeddings and (B, C, S, S) BEVs -> (B, N, d) BEV-enhanced embeddings."""
        tokens = self.token_norm(self.unet(bev))
        return nodes + self.attention(self.node_norm(nodes), tokens, tokens, need_weights=False)[0]
