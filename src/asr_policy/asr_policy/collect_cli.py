"""asr_collect: offline-RL data, N episodes of the expert with a little exploration noise on training scenes,
one bag each: in headless worker processes, or over DDS in one long-lived node graph (--over-dds)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import NamedTuple

from tqdm import tqdm

from asr_common import names
from asr_common.bag.reading import read_topic
from asr_common.bag.writer import check_new_bag_folder
from asr_common.cli import run_command
from asr_common.errors import ConfigError
from asr_policy.episode_bag import EpisodeBag
from asr_policy.headless import load_settings, run_episode
from asr_policy.over_dds import DdsEpisode, DdsOutcome, run_over_dds
from asr_policy.workers import add_worker_arguments, default_threads, in_workers, jobs_of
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
    add_worker_arguments(parser, over_dds_help="run the episodes over DDS in one launch of explore.yaml, the bridge's "
                                               'reset_episode between them (the launch log and the saved maps go to '
                                               'the output folder too)')
    return parser


class Episode(NamedTuple):
    """One collection episode: its bag's folder and the settings it runs with."""

    bag: Path
    scene: str
    seed: int
    overrides: tuple[str, ...]


def episodes_of(args: argparse.Namespace) -> list[Episode]:
    """Episode k on training scene ``first + k`` of the family, with that seed for the policy and the sampling."""
    out = []
    for k in range(args.episodes):
        name, seed = f'episode_{args.first + k:05d}', seed_for(SeedFamily.TRAIN, args.first + k)
        overrides = [f'sim_bridge:scene:={args.scene}', f'sim_bridge:seed:={seed}', f'policy:policy:={args.policy}',
                     f'policy:epsilon:={args.epsilon}', f'policy:seed:={seed}', f'skeleton:seed:={seed}',
                     f'sim_bridge:episode_id:={name}']
        overrides += [f'sim_bridge:frame_budget:={args.budget}'] if args.budget else []
        out.append(Episode(args.output / name, args.scene, seed, (*overrides, *args.param)))
    return out


def collect_episode(episode: Episode) -> dict:
    """Run one episode into its bag (in a worker process); its line of the index."""
    bag = EpisodeBag(episode.bag)
    try:
        summary = run_episode(load_settings(episode.overrides), sink=bag)
    finally:
        bag.close()
    return {'bag': episode.bag.name, 'scene': episode.scene, 'seed': episode.seed, 'frames': summary.frames,
            'decisions': len(summary.records), 'complete': summary.terminal,
            'return': sum(r.reward for r in summary.records), 'ending': summary.ending,
            'wall_seconds': summary.wall_seconds}


def collect_over_dds(args: argparse.Namespace, work: list[Episode]) -> list[dict]:
    """The episodes in one node graph over DDS; their lines of the index."""
    common = [f'policy:policy:={args.policy}', f'policy:epsilon:={args.epsilon}',
              *([f'sim_bridge:frame_budget:={args.budget}'] if args.budget else []), *args.param]
    episodes = [DdsEpisode(e.bag.name, e.scene, e.seed, {'policy': {'seed': e.seed}, 'skeleton': {'seed': e.seed}})
                for e in work]
    print(f'{len(work)} episodes over DDS in one node graph (its log: {args.output / "launch.log"})')
    with tqdm(total=len(work), desc='episodes', unit='episode') as bar:
        outcomes = run_over_dds(episodes, overrides=common, folder=args.output, on_result=lambda _: bar.update())
    return [_index_line(o, episode) for o, episode in zip(outcomes, work)]


def _index_line(outcome: DdsOutcome, episode: Episode) -> dict:
    rewards = [r.reward for r in read_topic(outcome.bag, '/' + names.DECISION_RECORD)]
    result = outcome.result
    return {'bag': outcome.bag.name, 'scene': episode.scene, 'seed': episode.seed, 'frames': result.frames_used,
            'decisions': len(rewards), 'complete': result.terminal, 'return': sum(rewards), 'ending': result.ending,
            'wall_seconds': outcome.wall_seconds}


def collect(args: argparse.Namespace) -> None:
    jobs = jobs_of(args)
    if args.episodes < 1 or not 0.0 <= args.epsilon <= 1.0:
        raise ConfigError('--episodes must be at least 1 and --epsilon within [0, 1].')
    work = episodes_of(args)
    for episode in work:
        check_new_bag_folder(episode.bag)
    if args.over_dds:
        index = collect_over_dds(args, work)
    else:
        threads = args.threads or default_threads(jobs)
        print(f'{len(work)} episodes on {jobs} processes of {threads} threads')
        done = tqdm(in_workers(collect_episode, work, processes=jobs, threads=threads), total=len(work),
                    desc='episodes', unit='episode')
        index = sorted(done, key=lambda e: e['bag'])
    (args.output / 'episodes.json').write_text(json.dumps(index, indent=2) + '\n')
    complete = sum(e['complete'] for e in index)
    print(f'{len(index)} episodes in {args.output} ({complete} complete); index: {args.output / "episodes.json"}')


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    return run_command('asr_collect', lambda: collect(args))


if __name__ == '__main__':
    sys.exit(main())
