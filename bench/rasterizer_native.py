"""Rasteriser forward + backward: the native CPU compositor against the PyTorch reference, side by side.

For each surfel count and image size, times one training-style step (render, loss on
every map, backward) with each backend, and prints the ratio. The native code replaces
the binning and compositing, forward and backward; the projection (and its backward)
stays in PyTorch for both, so it bounds the ratio.

    source scripts/env.sh && python bench/rasterizer_native.py --threads 2
"""

from __future__ import annotations

import argparse
import time

import torch

from asr_mapping.rasterizer import Backend, Camera, Surfels, rasterize


def surfels_in_view(count: int, *, seed: int = 0) -> Surfels:
    """``count`` surfels of 1-4 cm, 1.5 to 4.5 m in front of the camera: a room's wall at mapping density."""
    g = torch.Generator().manual_seed(seed)
    means = torch.stack([torch.rand(count, generator=g) * 3.2 - 1.6, torch.rand(count, generator=g) * 2.4 - 1.2,
                         torch.rand(count, generator=g) * 3 + 1.5], 1)
    return Surfels(means, torch.randn(count, 4, generator=g), torch.rand(count, 2, generator=g) * 0.03 + 0.01,
                   torch.rand(count, 3, generator=g), torch.rand(count, generator=g) * 0.9 + 0.1,
                   torch.rand(count, generator=g))


def step_time(surfels: Surfels, camera: Camera, backend: Backend, repeats: int) -> float:
    """Median seconds of render + backward of a loss on every map."""
    times = []
    for _ in range(repeats):
        leaves = Surfels(*(field.clone().requires_grad_(True) for field in surfels))
        start = time.perf_counter()
        render = rasterize(leaves, camera, backend=backend)
        sum(m.sum() for m in render).backward()
        times.append(time.perf_counter() - start)
    return sorted(times)[len(times) // 2]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--counts', type=int, nargs='+', default=[10_000, 50_000, 200_000])
    parser.add_argument('--sizes', type=int, nargs='+', default=[64, 128])
    parser.add_argument('--repeats', type=int, default=5)
    parser.add_argument('--threads', type=int, default=2, help='torch intra-op threads (the native tiles run on them)')
    args = parser.parse_args()
    if min(args.counts) < 1 or min(args.sizes) < 8 or args.repeats < 1 or args.threads < 1:
        parser.error('counts and repeats must be at least 1, sizes at least 8, threads at least 1')
    torch.set_num_threads(args.threads)
    print(f'{args.threads} threads, median of {args.repeats}; forward + backward per step')
    print(f'{"surfels":>8} {"image":>8} {"reference s":>12} {"native s":>9} {"ratio":>6}')
    for count in args.counts:
        surfels = surfels_in_view(count)
        for size in args.sizes:
            f = 0.8 * size
            camera = Camera(size, size, f, f, size / 2 - 0.5, size / 2 - 0.5, torch.eye(3), torch.zeros(3))
            reference = step_time(surfels, camera, Backend.REFERENCE, args.repeats)
            ours = step_time(surfels, camera, Backend.NATIVE, args.repeats)
            print(f'{count:>8} {size:>4}x{size:<3} {reference:>12.4f} {ours:>9.4f} {reference / ours:>5.1f}x')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
