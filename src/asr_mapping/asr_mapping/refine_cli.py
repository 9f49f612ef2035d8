"""``asr_map_refine``: re-optimise a recorded episode's map from all its frames, and say what it gained.

Reads the bag's frames (colour, depth, camera info, camera pose, paired as the mapping
node pairs them) and the map the episode saved, runs Adam steps on every frame but the
held-out ones at full resolution (or --size), and writes ``map_refined.ply`` and
``refine.json`` beside the original map: photometric PSNR and depth MAE on the held-out
frames before and after. It needs nothing but the bag and the map, so a real robot's episode
refines as a simulated one does; ``asr_map_metrics`` (asr_experiments) measures both maps on
novel views against a simulated scene's ground truth.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import Counter
from pathlib import Path

from tqdm import tqdm

from asr_common.bag.frames import read_frames
from asr_common.cli import run_command
from asr_common.errors import ConfigError
from asr_common.threads import limit_threads, resolve
from asr_mapping.mapper import torch_device
from asr_mapping.ply import read_ply, write_ply
from asr_mapping.refine import FrameScores, refinement_map, score_frames


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog='asr_map_refine', description=__doc__.strip().splitlines()[0],
                                     epilog='Example: asr_map_refine bags/explore_X --iterations 600')
    parser.add_argument('bag', type=Path, help="the episode's bag (the recorder's topics)")
    parser.add_argument('--map', type=Path, help="the episode's map.ply (default: <bag>_map/map.ply)")
    parser.add_argument('--output', type=Path,
                        help="folder of map_refined.ply and refine.json, created if missing (default: the map's)")
    parser.add_argument('--iterations', type=int, default=300, help='Adam steps, one frame each (default 300)')
    parser.add_argument('--size', type=int, nargs=2, metavar=('WIDTH', 'HEIGHT'),
                        help="training image size (default: the frames' own, full resolution)")
    parser.add_argument('--holdout', type=int, default=8,
                        help='every N-th frame is held out of the optimisation and scored (default 8; 0: none)')
    parser.add_argument('--device', default='auto', help='torch device: auto (CUDA when present), cpu or cuda[:N]')
    parser.add_argument('--threads', type=int, default=0, help='torch threads (0: every core)')
    parser.add_argument('--seed', type=int, default=0, help='seed of the frame order (default 0)')
    return parser


def _check(args: argparse.Namespace) -> None:
    if args.iterations < 1:
        raise ConfigError('--iterations must be at least 1.')
    if args.size and min(args.size) < 8:
        raise ConfigError('--size must be at least 8x8.')
    if args.holdout == 1 or args.holdout < 0:
        raise ConfigError('--holdout must be 0 (none) or at least 2 (one frame in N).')


def _line(name: str, scores: FrameScores) -> str:
    return (f'{name:>8}: PSNR {scores.psnr:6.2f} dB, depth MAE {scores.depth_mae:.3f} m '
            f'on {scores.frames} held-out frames')


def run(args: argparse.Namespace) -> dict:
    _check(args)
    map_path = args.map or args.bag.parent / f'{args.bag.name}_map' / 'map.ply'
    output = args.output or map_path.parent
    if output.exists() and not output.is_dir():
        raise ConfigError(f'cannot write to {output}: it is not a folder.')
    limit_threads(resolve(args.threads))
    original = read_ply(map_path)
    recorded = read_frames(args.bag)
    if not recorded.frames:
        reasons = f' ({recorded.dropped[0]})' if recorded.dropped else ''
        raise ConfigError(f"bag '{args.bag}' holds no complete frame{reasons}.")
    first = recorded.frames[0]
    size = tuple(args.size) if args.size else (first.rgb.shape[1], first.rgb.shape[0])
    surfel_map, held_out = refinement_map(original, recorded.frames, size=size, holdout=args.holdout, seed=args.seed,
                                          device=torch_device(args.device))
    print(f"Refining '{map_path}' ({len(original.means)} Gaussians) on {len(surfel_map.keyframes)} frames of "
          f'{args.bag} at {size[0]}x{size[1]}, {len(held_out)} held out, {len(recorded.dropped)} dropped; '
          f'{args.iterations} Adam steps on {surfel_map.device}')
    for reason, count in Counter(recorded.dropped).most_common():
        print(f'  dropped {count} frame{"s" if count > 1 else ""}: {reason}')
    before = score_frames(surfel_map, held_out)
    start = time.perf_counter()
    with tqdm(total=args.iterations, desc='refining', unit='step') as bar:
        def step(loss: float) -> None:
            bar.set_postfix(loss=f'{loss:.4f}', refresh=False)
            bar.update()
        surfel_map.refine(args.iterations, progress=step)
    seconds = time.perf_counter() - start
    after = score_frames(surfel_map, held_out)
    refined = surfel_map.surfels()
    output.mkdir(parents=True, exist_ok=True)
    refined_path = write_ply(refined._replace(confidences=refined.confidences.detach()), output / 'map_refined.ply')
    print(f'{args.iterations} steps in {seconds:.1f} s ({seconds / args.iterations:.3f} s a step); '
          f'wrote {refined_path}')
    print(_line('before', before))
    print(_line('after', after))
    print(f'Novel views of both maps against a simulated scene: asr_map_metrics {map_path} {refined_path} '
          f'--bag {args.bag}')
    result = {'bag': str(args.bag), 'map': str(map_path), 'refined': str(refined_path), 'size': list(size),
              'frames': len(surfel_map.keyframes), 'held_out': len(held_out), 'dropped': len(recorded.dropped),
              'iterations': args.iterations, 'seconds': seconds, 'device': str(surfel_map.device),
              'held_out_before': before._asdict(), 'held_out_after': after._asdict()}
    (output / 'refine.json').write_text(json.dumps(result, indent=2) + '\n')
    return result


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    return run_command('asr_map_refine', lambda: run(args))


if __name__ == '__main__':
    sys.exit(main())
