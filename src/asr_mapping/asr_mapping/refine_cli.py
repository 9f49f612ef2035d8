"""``asr_map_refine``: re-optimise a recorded episode's map from all its frames, and say what it gained.

Reads the bag's frames (colour, depth, camera info, camera pose, paired as the mapping
node pairs them) and the map the episode saved, runs Adam steps on every frame but the
held-out ones at full resolution (or --size), and writes ``map_refined.ply`` and
``refine.json`` beside the original map: photometric PSNR and depth MAE on the held-out
frames before and after, and for a simulated episode the novel-view metrics against the
scene's ground truth (as asr_map_metrics computes them) for both maps.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import Counter
from pathlib import Path

from tqdm import tqdm

from asr_common.cli import run_command
from asr_common.errors import ConfigError
from asr_common.threads import limit_threads, resolve
from asr_mapping.episode import read_episode
from asr_mapping.mapper import torch_device
from asr_mapping.metrics import Metrics, sample_test_views
from asr_mapping.ply import read_ply, write_ply
from asr_mapping.refine import FrameScores, read_frames, refinement_map, score_frames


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
    parser.add_argument('--views', type=int, default=20,
                        help='novel test views against a simulated scene\'s ground truth (default 20; 0: none)')
    parser.add_argument('--view-size', type=int, default=128, help='size of those test views (default 128)')
    return parser


def _check(args: argparse.Namespace) -> None:
    if args.iterations < 1:
        raise ConfigError('--iterations must be at least 1.')
    if args.size and min(args.size) < 8:
        raise ConfigError('--size must be at least 8x8.')
    if args.holdout == 1 or args.holdout < 0:
        raise ConfigError('--holdout must be 0 (none) or at least 2 (one frame in N).')
    if args.views < 0 or args.view_size < 8:
        raise ConfigError('--views must be at least 0 and --view-size at least 8.')


def _scene_metrics(args: argparse.Namespace, maps: dict[str, object]) -> dict[str, Metrics] | None:
    """Novel-view metrics of each map against the simulated scene the bag names (None for a real robot's bag)."""
    episode = read_episode(args.bag)
    if args.views == 0 or episode.scene is None:
        return None
    from asr_mapping.evaluation import evaluate  # noqa: PLC0415 - the simulator, for simulated bags only
    from asr_sim_bridge.sim.builtin_scenes import BUILTIN_SCENES  # noqa: PLC0415
    from asr_sim_bridge.sim.world import load_scene  # noqa: PLC0415

    if episode.scene not in BUILTIN_SCENES:  # the bag names a mesh file's stem only, not the file or its options
        print(f"The bag's scene '{episode.scene}' is a mesh file's: no novel-view metrics here; asr_map_metrics "
              'measures map_refined.ply against it with --scene FILE.')
        return None
    scene = load_scene(episode.scene, seed=episode.seed or 0)
    views = sample_test_views(scene.free_space, args.views, seed=7,
                              trajectory=episode.positions if len(episode.positions) else None)
    return {name: evaluate(surfels, scene, views, width=args.view_size, height=args.view_size)
            for name, surfels in maps.items()}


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
    scene = _scene_metrics(args, {'before': original, 'after': refined})
    for name, m in (scene or {}).items():
        print(f'{name:>8}: novel views PSNR {m.psnr:6.2f} dB, SSIM {m.ssim:.3f}, depth MAE {m.depth_mae:.3f} m, '
              f'completeness {m.completeness:.3f}')
    result = {'bag': str(args.bag), 'map': str(map_path), 'refined': str(refined_path), 'size': list(size),
              'frames': len(surfel_map.keyframes), 'held_out': len(held_out), 'dropped': len(recorded.dropped),
              'iterations': args.iterations, 'seconds': seconds, 'device': str(surfel_map.device),
              'held_out_before': before._asdict(), 'held_out_after': after._asdict(),
              'novel_views': {k: m._asdict() for k, m in scene.items()} if scene else None}
    (output / 'refine.json').write_text(json.dumps(result, indent=2) + '\n')
    return result


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    return run_command('asr_map_refine', lambda: run(args))


if __name__ == '__main__':
    sys.exit(main())
