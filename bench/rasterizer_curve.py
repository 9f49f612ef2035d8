"""Rasteriser forward + backward time against the number of surfels, at a training resolution.

Random surfels (1-5 cm, random orientations) fill the view 1-4 m in front of the
camera; the loss is an L1 on colour, depth and opacity, as in mapping. Prints one
row per count and, with --plot, writes the curve as a PNG.

    source scripts/env.sh && python bench/rasterizer_curve.py --counts 10000 50000 200000 \\
        --plot bench/rasterizer_curve.png
"""

from __future__ import annotations

import argparse
import time

import torch

from asr_mapping.rasterizer import Camera, Surfels, rasterize


def surfels(n: int, *, device: torch.device, seed: int = 0) -> Surfels:
    g = torch.Generator().manual_seed(seed)
    z = torch.rand(n, generator=g) * 3 + 1
    x = (torch.rand(n, generator=g) - 0.5) * 1.2 * z
    y = (torch.rand(n, generator=g) - 0.5) * 1.2 * z
    fields = (torch.stack([x, y, z], 1), torch.randn(n, 4, generator=g), torch.rand(n, 2, generator=g) * 0.04 + 0.01,
              torch.rand(n, 3, generator=g), torch.rand(n, generator=g) * 0.9 + 0.05, torch.rand(n, generator=g))
    return Surfels(*(f.to(device).requires_grad_(i < 5) for i, f in enumerate(fields)))


def time_step(n: int, size: int, device: torch.device, repeats: int) -> tuple[float, float]:
    cam = Camera(size, size, size / (2 * 0.577), size / (2 * 0.577), (size - 1) / 2, (size - 1) / 2,
                 torch.eye(3, device=device), torch.zeros(3, device=device))
    s = surfels(n, device=device)
    forward = backward = 0.0
    for _ in range(repeats):
        start = time.perf_counter()
        r = rasterize(s, cam)
        loss = r.colour.abs().mean() + r.depth.abs().mean() + r.opacity.mean()
        if device.type == 'cuda':
            torch.cuda.synchronize()
        middle = time.perf_counter()
        loss.backward()
        if device.type == 'cuda':
            torch.cuda.synchronize()
        forward += middle - start
        backward += time.perf_counter() - middle
    return forward / repeats, backward / repeats


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--counts', type=int, nargs='+', default=[10_000, 25_000, 50_000, 100_000, 200_000])
    parser.add_argument('--size', type=int, default=64, help='training resolution (square; the CPU default is 64)')
    parser.add_argument('--repeats', type=int, default=2)
    parser.add_argument('--device', default='cuda' if torch.cuda.is_available() else 'cpu')
    parser.add_argument('--plot', help='write the curve to this PNG')
    args = parser.parse_args()
    device = torch.device(args.device)
    torch.set_num_threads(max(1, torch.get_num_threads()))
    rows = []
    time_step(100, args.size, device, 1)  # warm-up: the first backward imports torch's checkpoint machinery
    print(f'{args.size}x{args.size} on {device} ({torch.get_num_threads()} threads)')
    for n in args.counts:
        forward, backward = time_step(n, args.size, device, args.repeats)
        rows.append((n, forward, backward))
        print(f'{n:>8} surfels: forward {1000 * forward:8.1f} ms, backward {1000 * backward:8.1f} ms, '
              f'total {1000 * (forward + backward):8.1f} ms', flush=True)
    if args.plot:
        import matplotlib  # noqa: PLC0415 - optional, only for --plot

        matplotlib.use('Agg')
        import matplotlib.pyplot as plt  # noqa: PLC0415 - only after matplotlib.use('Agg')

        fig, ax = plt.subplots(figsize=(6, 4))
        counts = [r[0] for r in rows]
        ax.plot(counts, [1000 * r[1] for r in rows], 'o-', label='forward')
        ax.plot(counts, [1000 * (r[1] + r[2]) for r in rows], 's-', label='forward + backward')
        ax.set_xlabel('surfels')
        ax.set_ylabel('ms per step')
        ax.set_title(f'Surfel rasteriser, {args.size}x{args.size}, {device}')
        ax.grid(True, alpha=0.3)
        ax.legend()
        fig.tight_layout()
        fig.savefig(args.plot, dpi=120)
        print(f'curve written to {args.plot}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
