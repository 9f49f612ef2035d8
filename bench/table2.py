"""Table II: each method's map after offline refinement (asr_map_refine), beside the episode's own map.

For each method it runs the main job's episode over DDS (explore.launch.yaml, the full profile, the
scene and seed given) with that policy, unless ``--bag METHOD=BAG`` names one already recorded; then
``asr_map_refine`` on the bag, and ``asr_map_metrics`` on both maps at the frames' size (the same test
views for both). It prints a Markdown table: PSNR, SSIM, depth MAE and completeness of each map, the
refinement's time and its gain on the held-out frames.

    source scripts/env.sh && python bench/table2.py --methods activegs learned \\
        --bag activegs=bags/explore_X
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path


def episode(method: str, bag: Path, *, scene: str, seed: int) -> None:
    """The main job's episode with ``method``'s policy, recorded in ``bag`` with its map beside it."""
    subprocess.run(['asr_launch', 'asr_bringup', 'explore.launch.yaml', '--param', f'episode_recorder:output:={bag}',
                    '--param', f'policy:map_directory:={bag}_map', '--param', f'policy:policy:={method}',
                    '--param', f'sim_bridge:scene:={scene}', '--param', f'sim_bridge:seed:={seed}'], check=True)


def refined_scores(bag: Path, *, iterations: int, views: int) -> dict:
    """The refinement's record (refine.json) and both maps' novel-view metrics."""
    subprocess.run(['asr_map_refine', str(bag), '--iterations', str(iterations)], check=True)
    folder = Path(f'{bag}_map')
    scores = folder / 'metrics.json'
    subprocess.run(['asr_map_metrics', str(folder / 'map.ply'), str(folder / 'map_refined.ply'), '--bag', str(bag),
                    '--views', str(views), '--json', str(scores)], check=True)
    return {'refine': json.loads((folder / 'refine.json').read_text()), 'metrics': json.loads(scores.read_text())}


def rows(method: str, result: dict) -> list[str]:
    refine, metrics = result['refine'], result['metrics']
    before, after = (metrics['maps'][refine[key]] for key in ('map', 'refined'))
    held = refine['held_out_before']['psnr'], refine['held_out_after']['psnr']
    size = f"{metrics['width']}x{metrics['height']}"

    def row(label: str, m: dict, extra: str) -> str:
        return (f"| {method} | {label} | {m['psnr']:.2f} dB | {m['ssim']:.3f} | {m['depth_mae']:.3f} m | "
                f"{m['completeness']:.3f} | {size} | {extra} |")
    seconds, steps = refine['seconds'], refine['iterations']
    return [row('the episode', before, f'held-out frames {held[0]:.2f} dB'),
            row(f'refined, {steps} steps', after,
                f'held-out frames {held[1]:.2f} dB; {seconds:.0f} s ({seconds / steps:.2f} s a step)')]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--methods', nargs='+', default=['activegs', 'learned'], help='policies (default: both)')
    parser.add_argument('--bag', action='append', default=[], metavar='METHOD=BAG',
                        help="a method's episode already recorded (its map in BAG_map), not run again")
    parser.add_argument('--scene', default='apartment')
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--iterations', type=int, default=300, help="asr_map_refine's Adam steps (default 300)")
    parser.add_argument('--views', type=int, default=100, help='test views (default 100)')
    parser.add_argument('--output', type=Path, default=Path('results/table2'), help='where new episodes are recorded')
    args = parser.parse_args()
    given = dict(word.split('=', 1) for word in args.bag if '=' in word)
    if len(given) != len(args.bag):
        parser.error('--bag takes METHOD=BAG')
    table = []
    for method in args.methods:
        bag = Path(given[method]) if method in given else args.output / f'{method}_{args.scene}_{args.seed}'
        if method not in given:
            args.output.mkdir(parents=True, exist_ok=True)
            episode(method, bag, scene=args.scene, seed=args.seed)
        table += rows(method, refined_scores(bag, iterations=args.iterations, views=args.views))
    print('| method | map | PSNR | SSIM | DMAE | completeness | test views | refinement |')
    print('| --- | --- | --- | --- | --- | --- | --- | --- |')
    print('\n'.join(table))
    return 0


if __name__ == '__main__':
    sys.exit(main())
