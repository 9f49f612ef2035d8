"""``asr_map_metrics``: score saved maps (3DGS PLY) against a simulated scene's ground truth.

Prints PSNR, SSIM and depth MAE on test views drawn uniformly in the scene's free space
with random orientation (away from the episode's trajectory when a bag is given),
completeness and accuracy at 5 cm, and the same for a blank map as the floor every map
must clear. Several maps (an episode's and its refinement, say) are scored on the same
views. LPIPS is printed only when both weight files are given.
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
from asr_experiments.novel_views import TEST_VIEW_SIZE, blank_surfels, evaluate_maps
from asr_mapping.ply import read_ply
from asr_sim_bridge.scene_arguments import add_bridge_params_argument, add_scene_arguments, mesh_options_of, scene_of
from asr_sim_bridge.sim.world import load_scene

DEFAULT_SCENE = 'apartment'
BLANK = 'blank map'  # its key among the maps scored (theirs are paths)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog='asr_map_metrics', description=__doc__.strip().splitlines()[0],
                                     epilog='Example: asr_map_metrics bags/X_map/map.ply bags/X_map/map_refined.ply '
                                            '--bag bags/X')
    parser.add_argument('maps', type=Path, nargs='+', metavar='MAP',
                        help='map.ply written by the mapping node (save_map) or asr_map_refine; several are scored '
                             'on the same test views')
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
    parser.add_argument('--width', type=int,
                        help=f"test image width (60x60 degrees; default: the height of the bag's frames, else "
                             f'{TEST_VIEW_SIZE})')
    parser.add_argument('--height', type=int,
                        help=f"test image height (default: the height of the bag's frames, else {TEST_VIEW_SIZE})")
    parser.add_argument('--lpips-trunk', type=Path, help="torchvision AlexNet weights (alexnet-owt-*.pth)")
    parser.add_argument('--lpips-heads', type=Path, help="the lpips package's linear heads (weights/v0.1/alex.pth)")
    parser.add_argument('--json', type=Path, help='also write the metrics to this JSON file')
    return parser


def _format(name: str, m: Metrics) -> str:
    lpips = f'{m.lpips:.3f}' if m.lpips is not None else 'not computed (no weights given)'
    return (f'{name:>9}: PSNR {m.psnr:6.2f} dB  SSIM {m.ssim:.3f}  depth MAE {m.depth_mae:.3f} m  '
            f'completeness {m.completeness:.3f}  accuracy {m.accuracy:.3f}  LPIPS {lpips}')


def run(args: argparse.Namespace) -> dict:
    if args.views < 1 or any(side is not None and side < 8 for side in (args.width, args.height)):
        raise ConfigError('--views must be at least 1 and the test images at least 8x8.')
    if (args.lpips_trunk is None) != (args.lpips_heads is None):
        raise ConfigError('LPIPS needs both --lpips-trunk and --lpips-heads.')
    if args.json and not args.json.parent.is_dir():
        raise ConfigError(f'cannot write {args.json}: its folder does not exist.')
    maps = {path: read_ply(path) for path in args.maps}
    episode = read_episode(args.bag) if args.bag else Episode(None, None, np.zeros((0, 3)))
    name = scene_of(args, recorded=episode.scene) or DEFAULT_SCENE
    seed = args.seed if args.seed is not None else (episode.seed if episode.seed is not None else 0)
    scene = load_scene(name, seed=seed, mesh=mesh_options_of(args))
    lpips = Lpips.from_files(args.lpips_trunk, args.lpips_heads) if args.lpips_trunk else None
    views = sample_test_views(scene.free_space, args.views, seed=args.view_seed,
                              trajectory=episode.positions if len(episode.positions) else None)
    width, height = view_size(args, episode)
    for path, surfels in maps.items():
        print(f"Map '{path}': {len(surfels.means)} Gaussians; scene '{name}' seed {seed}; {args.views} test views at "
              f'{width}x{height}' + (f', {len(episode.positions)} trajectory poses kept away' if args.bag else ''))
    scored = evaluate_maps({**maps, BLANK: blank_surfels()}, scene, views, width=width, height=height, lpips=lpips,
                           progress=True)
    blank = scored.pop(BLANK)
    labels = {path: 'map' if len(maps) == 1 else _label(path, list(maps)) for path in maps}
    for path, metrics in scored.items():
        print(_format(labels[path], metrics))
    print(_format('blank map', blank))
    first = args.maps[0]
    return {'map': str(first), 'scene': name, 'seed': seed, 'views': args.views, 'width': width, 'height': height,
            'gaussians': len(maps[first].means),
            'metrics': scored[first]._asdict(), 'maps': {str(p): m._asdict() for p, m in scored.items()},
            'blank': blank._asdict()}


def view_size(args: argparse.Namespace, episode: Episode) -> tuple[int, int]:
    """The test images' size: as asked, else square and as tall as the episode's frames, else 512x512."""
    side = episode.frame_size[1] if episode.frame_size else TEST_VIEW_SIZE
    return args.width or side, args.height or side


def _label(path: Path, paths: list[Path]) -> str:
    """A map's name in the printed table: its file name, or its whole path where two share a name."""
    return path.name if [p.name for p in paths].count(path.name) == 1 else str(path)


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)

    def work() -> None:
        result = run(args)
        if args.json:
            args.json.write_text(json.dumps(result, indent=2) + '\n')
    return run_command('asr_map_metrics', work)


if __name__ == '__main__':
    sys.exit(main())
