"""Rasteriser forward + backward time against the number of surfels: native against the PyTorch reference.

Random surfels (1-5 cm, random orientations) fill the view 1-4 m in front of the
camera; the loss is an L1 on colour, depth and opacity, as in mapping. For each image
size and surfel count, times a step with each backend (the native one on the CPU only)
and prints the ratio; with --plot, writes the curves as a PNG.

    source scripts/env.sh && python bench/rasterizer_curve.py --counts 10000 50000 200000 --sizes 64 128 \\
        --plot bench/rasterizer_curve.png
"""

from __future__ import annotations

import argparse
import time

import torch

from asr_mapping.rasterizer import Backend, Camera, Surfels, rasterize


def surfels(n: int, *, device: torch.device, seed: int = 0) -> Surfels:
    g = torch.Generator().manual_seed(seed)
    z = torch.rand(n, generator=g) * 3 + 1
    x = (torch.rand(n, generator=g) - 0.5) * 1.2 * z
    y = (torch.rand(n, generator=g) - 0.5) * 1.2 * z
    fields = (torch.stack([x, y, z], 1), torch.randn(n, 4, generator=g), torch.rand(n, 2, generator=g) * 0.04 + 0.01,
              torch.rand(n, 3, generator=g), torch.rand(n, generator=g) * 0.9 + 0.05, torch.rand(n, generator=g))
    return Surfels(*(f.to(device).requires_grad_(i < 5) for i, f in enumerate(fields)))


def time_step(n: int, size: int, device: torch.device, backend: Backend, repeats: int) -> tuple[float, float]:
    """Median forward and backward seconds of one training-style step."""
    cam = Camera(size, size, size / (2 * 0.577), size / (2 * 0.577), (size - 1) / 2, (size - 1) / 2,
                 torch.eye(3, device=device), torch.zeros(3, device=device))
    s = surfels(n, device=device)
    forward, backward = [], []
    for _ in range(repeats):
        start = time.perf_counter()
        r = rasterize(s, cam, backend=backend)
        loss = r.colour.abs().mean() + r.depth.abs().mean() + r.opacity.mean()
        if device.type == 'cuda':
            torch.cuda.synchronize()
        middle = time.perf_counter()
        loss.backward()
        if device.type == 'cuda':
            torch.cuda.synchronize()
        forward.append(middle - start)
        backward.append(time.perf_counter() - middle)
    return sorted(forward)[repeats // 2], sorted(backward)[repeats // 2]


def plot(rows: list[tuple], path: str, device: torch.device) -> None:
    import matplotlib  # noqa: PLC0415 - optional, only for --plot

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt  # noqa: PLC0415 - only after matplotlib.use('Agg')

    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    for size, backend in sorted({(r[0], r[1]) for r in rows}):
        points = [(r[2], 1000 * (r[3] + r[4])) for r in rows if (r[0], r[1]) == (size, backend)]
        ax.plot(*zip(*points), 'o-' if backend is Backend.NATIVE else 's--', label=f'{backend.value}, {size}x{size}')
    ax.set_xscale('log')
    ax.set_yscale('log')
    ax.set_xlabel('surfels')
    ax.set_ylabel('ms per step (forward + backward)')
    ax.set_title(f'Surfel rasteriser on {device} ({torch.get_num_threads()} threads)')
    ax.grid(True, which='both', alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    print(f'curves written to {path}')


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--counts', type=int, nargs='+', default=[10_000, 50_000, 200_000])
    parser.add_argument('--sizes', type=int, nargs='+', default=[64, 128], help='training resolutions (square)')
    parser.add_argument('--repeats', type=int, default=5)
    parser.add_argument('--threads', type=int, default=0, help='torch threads (0: every core)')
    parser.add_argument('--device', default='cuda' if torch.cuda.is_available() else 'cpu')
    parser.add_argument('--plot', help='write the curves to this PNG')
    args = parser.parse_args()
    if min(args.counts) < 1 or min(args.sizes) < 8 or args.repeats < 1 or args.threads < 0:
        parser.error('counts and repeats must be at least 1, sizes at least 8, threads at least 0')
    device = torch.device(args.device)
    if args.threads:
        torch.set_num_threads(args.threads)
    backends = [Backend.REFERENCE] + ([Backend.NATIVE] if device.type == 'cpu' else [])
    for backend in backends:  # warm-up: the first backward imports torch's checkpoint machinery
        time_step(100, 16, device, backend, 1)
    print(f'{device}, {torch.get_num_threads()} threads, median of {args.repeats}; ms per step')
    rows = []
    for size in args.sizes:
        for n in args.counts:
            times = {b: time_step(n, size, device, b, args.repeats) for b in backends}
            rows += [(size, b, n, *t) for b, t in times.items()]
            line = '  '.join(f'{b.value} {1000 * f:7.1f} + {1000 * bw:7.1f} = {1000 * (f + bw):7.1f}'
                             for b, (f, bw) in times.items())
            ratio = (f' ({sum(times[Backend.REFERENCE]) / sum(times[Backend.NATIVE]):.1f}x)'
                     if Backend.NATIVE in times else '')
            print(f'{size:>4}x{size:<4} {n:>7} surfels: {line}{ratio}', flush=True)
    if args.plot:
        plot(rows, args.plot, device)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
