"""asr_collect: offline-RL data, N episodes of the expert with a little exploration noise on training scenes, one bag each."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from tqdm import tqdm

from asr_policy.episode_bag import EpisodeBag
from asr_policy.headless import load_settings, run_episode
from asr_sim_bridge.bag.errors import ConfigError
from asr_sim_bridge.cli import run_command
from asr_sim_bridge.bag.writer import check_new_bag_folder
from asr_sim_bridge.sim.builtin_scenes import BUILTIN_SCENES, SeedFamily, seed_for


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='asr_collect', description=__doc__,
        epilog='Episode k runs on training scene k of the family (seeds 0, 1, ...) with policy and sampling seed k. '
               'e.g. asr_collect --episodes 500 --scene apartment --output bags/dataset')
    parser.add_argument('--episodes', type=int, required=True, help='how many episodes (bags)')
    parser.add_argument('--scene', default='apartment', choices=BUILTIN_SCENES, help='built-in scene family')
    parser.add_argument('--first', type=int, default=0, help='index of the first training scene')
    parser.add_argument('--policy', default='activegs', help='the expert (default activegs)')
    parser.add_argument('--epsilon', type=float, default=0.1, help='exploration noise: share of random decisions')
    parser.add_argument('--budget', type=int, help='frame budget (default: the bridge YAML, 200)')
    parser.add_argument('--param', action='append', default=[], metavar='NODE:NAME:=VALUE',
                        help='any node parameter, for every episode (repeatable)')
    parser.add_argument('--output', type=Path, required=True, help='folder that receives one bag per episode')
    return parser


def collect(args: argparse.Namespace) -> None:
    if args.episodes < 1 or not 0.0 <= args.epsilon <= 1.0:
        raise ConfigError('--episodes must be at least 1 and --epsilon within [0, 1].')
    names = [f'episode_{args.first + k:05d}' for k in range(args.episodes)]
    for name in names:
        check_new_bag_folder(args.output / name)
    index = []
    for k, name in enumerate(tqdm(names, desc='episodes', unit='episode')):
        seed = seed_for(SeedFamily.TRAIN, args.first + k)
        overrides = [f'sim_bridge:scene:={args.scene}', f'sim_bridge:seed:={seed}', f'policy:policy:={args.policy}',
                     f'policy:epsilon:={args.epsilon}', f'policy:seed:={seed}', f'skeleton:seed:={seed}',
                     f'sim_bridge:episode_id:={name}']
        overrides += [f'sim_bridge:frame_budget:={args.budget}'] if args.budget else []
        bag = EpisodeBag(args.output / name)
        try:
            summary = run_episode(load_settings([*overrides, *args.param]), sink=bag)
        finally:
            bag.close()
        index.append({'bag': name, 'scene': args.scene, 'seed': seed, 'frames': summary.frames,
                      'decisions': len(summary.records), 'complete': summary.terminal,
                      'return': sum(r.reward for r in summary.records), 'ending': summary.ending})
    (args.output / 'episodes.json').write_text(json.dumps(index, indent=2) + '\n')
    done = sum(e['complete'] for e in index)
    print(f'{len(index)} episodes in {args.output} ({done} complete); index: {args.output / "episodes.json"}')


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    return run_command('asr_collect', lambda: collect(args))


if __name__ == '__main__':
    sys.exit(main())
