"""``asr_map_metrics``: score a saved map (3DGS PLY) against a simulated scene's ground truth.

Prints PSNR, SSIM and depth MAE on test views drawn uniformly in the scene's free space
with random orientation (away from the episode's trajectory when a bag is given),
completeness and accuracy at 5 cm, and the same for a blank map as the floor every map
must clear. LPIPS is printed only when both weight files are given.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from asr_common.cli import run_command
from asr_common.errors import ConfigError
from asr_experiments.episode import Episode, read_episode
from asr_experiments.lpips import Lpips
from asr_experiments.map_quality import Metrics, sample_test_views
from asr_experiments.novel_views import blank_surfels, evaluate
from asr_mapping.ply import read_ply
from asr_sim_bridge.scene_arguments import add_bridge_params_argument, add_scene_arguments, mesh_options_of, scene_of
from asr_sim_bridge.sim.world import load_scene

DEFAULT_SCENE = 'apartment'


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog='asr_map_metrics', description=__doc__.strip().splitlines()[0],
                                     epilog='Example: asr_map_metrics bags/tour_X_map/map.ply --bag bags/tour_X')
    parser.add_argument('map', type=Path, help='map.ply written by the mapping node (save_map)')
    parser.add_argument('--bag', type=Path,
                        help="the episode's bag: names the scene and seed, and its camera poses are "
                             'kept 0.3 m from every test view')
    parser.add_argument('--seed', type=int, help="the scene's seed (default: the bag's, else 0)")
    add_scene_arguments(parser, default=None, scene_help=f"built-in scene or mesh file (default: the bag's, else "
                                                         f'{DEFAULT_SCENE}); a mesh file takes the options the '
                                                         'episode ran with')
    add_bridge_params_argument(parser)
    parser.add_argument('--views', type=int, default=100, help='test views (default 100)')
    parser.add_argument('--view-seed', type=int, default=7, help='seed of the test views (default 7)')
    parser.add_argument('--width', type=int, default=64, help='test image size (default 64x64, 60x60 degrees)')
    parser.add_argument('--height', type=int, default=64)
    parser.add_argument('--lpips-trunk', type=Path, help="torchvision AlexNet weights (alexnet-owt-*.pth)")
    parser.add_argument('--lpips-heads', type=Path, help="the lpips package's linear heads (weights/v0.1/alex.pth)")
    parser.add_argument('--json', type=Path, help='also write the metrics to this JSON file')
    return parser


def _format(name: str, m: Metrics) -> str:
    lpips = f'{m.lpips:.3f}' if m.lpips is not None else 'not computed (no weights given)'
    return (f'{name:>9}: PSNR {m.psnr:6.2f} dB  SSIM {m.ssim:.3f}  depth MAE {m.depth_mae:.3f} m  '
            f'completeness {m.completeness:.3f}  accuracy {m.accuracy:.3f}  LPIPS {lpips}')


def run(args: argparse.Namespace) -> dict:
    if args.views < 1 or args.width < 8 or args.height < 8:
        raise ConfigError('--views must be at least 1 and the test images at least 8x8.')
    if (args.lpips_trunk is None) != (args.lpips_heads is None):
        raise ConfigError('LPIPS needs both --lpips-trunk and --lpips-heads.')
    if args.json and not args.json.parent.is_dir():
        raise ConfigError(f'cannot write {args.json}: its folder does not exist.')
    surfels = read_ply(args.map)
    episode = read_episode(args.bag) if args.bag else Episode(None, None, np.zeros((0, 3)))
    name = scene_of(args, recorded=episode.scene) or DEFAULT_SCENE
    seed = args.seed if args.seed is not None else (episode.seed if episode.seed is not None else 0)
    scene = load_scene(name, seed=seed, mesh=mesh_options_of(args))
    lpips = Lpips.from_files(args.lpips_trunk, args.lpips_heads) if args.lpips_trunk else None
    views = sample_test_views(scene.free_space, args.views, seed=args.view_seed,
                              trajectory=episode.positions if len(episode.positions) else None)
    size = dict(width=args.width, height=args.height, lpips=lpips)
    print(f"Map '{args.map}': {len(surfels.means)} Gaussians; scene '{name}' seed {seed}; {args.views} test views at "
          f'{args.width}x{args.height}' + (f', {len(episode.positions)} trajectory poses kept away'
                                           if args.bag else ''))
    mapped = evaluate(surfels, scene, views, progress=True, **size)
    blank = evaluate(blank_surfels(), scene, views, **size)
    print(_format('map', mapped))
    print(_format('blank map', blank))
    return {'map': str(args.map), 'scene': name, 'seed': seed, 'views': args.views, 'gaussians': len(surfels.means),
            'metrics': mapped._asdict(), 'blank': blank._asdict()}


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)

    def work() -> None:
        result = run(args)
        if args.json:
            args.json.write_text(json.dumps(result, indent=2) + '\n')
    return run_command('asr_map_metrics', work)


if __name__ == '__main__':
    sys.exit(main())
