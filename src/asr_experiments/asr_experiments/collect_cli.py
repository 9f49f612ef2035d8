"""asr_collect: offline-RL data, N episodes of the expert with a little exploration noise on training scenes,
one bag each: in headless worker processes, as Ray tasks on a cluster (--engine ray), or over DDS in one
long-lived node graph (--over-dds). An interrupted collection goes on with --resume. With --dataset-only a bag
holds only the topics the training dataset reads, so that hundreds of episodes fit the disk."""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
from pathlib import Path
from typing import NamedTuple

from asr_common import names
from asr_common.bag.reading import read_topic
from asr_common.bag.topics import EPISODE_TOPICS, TopicSpec, parse_topic_specs
from asr_common.bag.writer import check_new_bag_folder
from asr_common.cli import run_command
from asr_common.errors import ConfigError, EpisodesFailed
from asr_experiments.engines import Engine, Outcome, run_tasks
from asr_experiments.episode_bag import EpisodeBag
from asr_experiments.headless import load_settings, run_episode
from asr_experiments.over_dds import DdsEpisode, DdsOutcome, run_over_dds
from asr_experiments.progress import EpisodeBar, ProgressLog
from asr_experiments.settings import add_setting_arguments, with_setting_words
from asr_experiments.workers import add_worker_arguments, engine_place, gpus_of, jobs_of, threads_of
from asr_policy.learned.dataset import STATUS_TOPIC
from asr_policy.learned.dataset import TOPICS as DATASET_TOPICS
from asr_sim_bridge.scene_arguments import add_scene_arguments, check_scene, mesh_overrides
from asr_sim_bridge.sim.builtin_scenes import BUILTIN_SCENES, SeedFamily, seed_for


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='asr_collect', description=__doc__,
        epilog='Episode k runs on training scene k of the family (seeds 0, 1, ...) with policy and sampling seed k. '
               'e.g. asr_collect --episodes 500 --scene apartment --output bags/dataset')
    parser.add_argument('--episodes', type=int, required=True, help='how many episodes (bags)')
    add_scene_arguments(parser, default='apartment', scene_help=f"built-in scene family ({', '.join(BUILTIN_SCENES)}; "
                                                                'episode k on its training scene k) or a mesh file '
                                                                '(every episode on it, policy seed k)')
    parser.add_argument('--first', type=int, default=0, help='index of the first training scene')
    parser.add_argument('--policy', default='activegs', help='the expert (default activegs)')
    parser.add_argument('--epsilon', type=float, default=0.1, help='exploration noise: share of random decisions')
    parser.add_argument('--budget', type=int, help="frame budget (default: the bridge's frame_budget, 200)")
    parser.add_argument('--dataset-only', action='store_true',
                        help='record only what asr_dataset reads (graph, bev, decision_record, episode_status): bags '
                             'for training, not for replay or reports (not with --over-dds)')
    add_setting_arguments(parser)
    parser.add_argument('--output', type=Path, required=True, help='folder that receives one bag per episode')
    add_worker_arguments(parser, over_dds_help='run the episodes over DDS in one launch of explore.launch.yaml, the '
                                               "bridge's reset_episode between them (the launch log and the saved maps "
                                               'go to the output folder too)')
    return parser


class Episode(NamedTuple):
    """One collection episode: its bag's folder and the settings it runs with."""

    bag: Path
    scene: str
    seed: int
    overrides: tuple[str, ...]
    topics: tuple[TopicSpec, ...] = ()  # what the bag records (empty: every topic of the node set)


def dataset_topics() -> tuple[TopicSpec, ...]:
    """The recorder's entries of the topics the training dataset reads."""
    wanted = {name.lstrip('/') for name in (*DATASET_TOPICS, STATUS_TOPIC)}
    return tuple(spec for spec in parse_topic_specs(list(EPISODE_TOPICS)) if spec.name.lstrip('/') in wanted)


def episodes_of(args: argparse.Namespace) -> list[Episode]:
    """Episode k on training scene ``first + k`` of the family, with that seed for the policy and the sampling."""
    out, topics = [], dataset_topics() if args.dataset_only else ()
    for k in range(args.episodes):
        name, seed = f'episode_{args.first + k:05d}', seed_for(SeedFamily.TRAIN, args.first + k)
        overrides = [f'sim_bridge:scene:={args.scene}', f'sim_bridge:seed:={seed}', f'policy:policy:={args.policy}',
                     f'policy:epsilon:={args.epsilon}', f'policy:seed:={seed}', f'skeleton:seed:={seed}',
                     f'sim_bridge:episode_id:={name}']
        overrides += [f'sim_bridge:frame_budget:={args.budget}'] if args.budget else []
        out.append(Episode(args.output / name, args.scene, seed, (*overrides, *args.param), topics))
    return out


def partial_folder(episode: Episode) -> Path:
    """Where a local worker writes ``episode``'s bag until it has ended: a bag in the output is a whole one."""
    return episode.bag.parent / '.partial' / episode.bag.name


def record_episode(episode: Episode, folder: Path) -> dict:
    """Run one episode into a new bag in ``folder``; its line of the index."""
    shutil.rmtree(folder, ignore_errors=True)  # an earlier try's, cut short
    bag = EpisodeBag(folder, topics=list(episode.topics) or None)
    try:
        summary = run_episode(load_settings(episode.overrides), sink=bag)
    finally:
        bag.close()
    return {'bag': episode.bag.name, 'scene': episode.scene, 'seed': episode.seed, 'frames': summary.frames,
            'decisions': len(summary.records), 'complete': summary.terminal,
            'return': sum(r.reward for r in summary.records), 'ending': summary.ending,
            'wall_seconds': summary.wall_seconds}


def collect_episode(episode: Episode) -> dict:
    """A local worker's task: the episode's bag in the output's partial folder; its line of the index."""
    return record_episode(episode, partial_folder(episode))


def collect_shipped(episode: Episode) -> tuple[dict, dict[str, bytes]]:
    """A Ray task's: the episode's bag in this node's temporary space, sent back as its files' bytes by name."""
    with tempfile.TemporaryDirectory(prefix='asr_collect_') as scratch:
        folder = Path(scratch) / episode.bag.name
        line = record_episode(episode, folder)
        return line, {path.name: path.read_bytes() for path in folder.iterdir() if path.is_file()}


def land(outcome: Outcome, *, shipped: bool) -> dict:
    """Move an ended episode's bag into the output (writing its files when they were shipped); its index line."""
    episode = outcome.item
    if outcome.error:
        return {'bag': episode.bag.name, 'scene': episode.scene, 'seed': episode.seed, 'error': outcome.error,
                'tries': outcome.tries}
    line, files = outcome.result if shipped else (outcome.result, {})
    partial = partial_folder(episode)
    if shipped:
        shutil.rmtree(partial, ignore_errors=True)
        partial.mkdir(parents=True)
        for name, data in files.items():
            (partial / name).write_bytes(data)
    partial.rename(episode.bag)
    return line


def collect_as_tasks(args: argparse.Namespace, work: list[Episode], *, jobs: int) -> None:
    """The episodes not done yet on the chosen engine, each landing in the output and the progress log as it ends."""
    if not args.resume:
        for episode in work:
            check_new_bag_folder(episode.bag)
    progress = ProgressLog(args.output, resume=args.resume)
    done = {e.bag.name for e in work if e.bag.name in progress.succeeded() and e.bag.is_dir()}
    todo = [e for e in work if e.bag.name not in done]
    for episode in todo:  # with --resume: a bag the log does not list as done is not this run's to overwrite
        check_new_bag_folder(episode.bag)
    threads, shipped = threads_of(args, jobs), args.engine is Engine.RAY
    print(f'{len(todo)} episodes {engine_place(args, jobs)} of {threads} threads'
          + (f' ({len(done)} done already)' if done else ''), flush=True)
    task = collect_shipped if shipped else collect_episode
    outcomes = run_tasks(task, todo, engine=args.engine, processes=jobs, threads=threads, retries=args.retries,
                         address=args.ray_address, gpus=gpus_of(args.param))
    with EpisodeBar(len(work), done=len(done)) as bar:
        for outcome in outcomes:
            line = land(outcome, shipped=shipped)
            progress.append({'id': line['bag'], **line})
            bar.update(failed=bool(outcome.error))
            print(f"{line['bag']}: " + (f"failed after {line['tries']} tries: {line['error']}" if outcome.error
                                        else f"{line['frames']} frames, {line['decisions']} decisions"), flush=True)
    shutil.rmtree(args.output / '.partial', ignore_errors=True)
    index = [{k: v for k, v in progress.lines[e.bag.name].items() if k != 'id'} for e in work]
    write_index(args.output, index)


def collect_over_dds(args: argparse.Namespace, work: list[Episode]) -> list[dict]:
    """The episodes in one node graph over DDS; their lines of the index."""
    common = [f'policy:policy:={args.policy}', f'policy:epsilon:={args.epsilon}',
              *([f'sim_bridge:frame_budget:={args.budget}'] if args.budget else []), *args.param]
    episodes = [DdsEpisode(e.bag.name, e.scene, e.seed, {'policy': {'seed': e.seed}, 'skeleton': {'seed': e.seed}})
                for e in work]
    print(f'{len(work)} episodes over DDS in one node graph (its log: {args.output / "launch.log"})')
    with EpisodeBar(len(work)) as bar:
        outcomes = run_over_dds(episodes, overrides=common, folder=args.output, on_result=lambda _: bar.update())
    return [_index_line(o, episode) for o, episode in zip(outcomes, work)]


def _index_line(outcome: DdsOutcome, episode: Episode) -> dict:
    rewards = [r.reward for r in read_topic(outcome.bag, '/' + names.DECISION_RECORD)]
    result = outcome.result
    return {'bag': outcome.bag.name, 'scene': episode.scene, 'seed': episode.seed, 'frames': result.frames_used,
            'decisions': len(rewards), 'complete': result.terminal, 'return': sum(rewards), 'ending': result.ending,
            'wall_seconds': outcome.wall_seconds}


def write_index(output: Path, index: list[dict]) -> None:
    """episodes.json, one line per episode in order; EpisodesFailed when some failed (the others are written)."""
    (output / 'episodes.json').write_text(json.dumps(index, indent=2) + '\n')
    failed = [e for e in index if e.get('error')]
    complete = sum(bool(e.get('complete')) for e in index)
    print(f'{len(index) - len(failed)} episodes in {output} ({complete} complete); index: {output / "episodes.json"}')
    if failed:
        raise EpisodesFailed(f"{len(failed)} of {len(index)} episodes failed ({failed[0]['bag']}: "
                             f"{failed[0]['error']}); episodes.json lists each, and --resume runs them again.")


def collect(args: argparse.Namespace) -> None:
    jobs = jobs_of(args)
    if args.episodes < 1 or not 0.0 <= args.epsilon <= 1.0:
        raise ConfigError('--episodes must be at least 1 and --epsilon within [0, 1].')
    if args.dataset_only and args.over_dds:
        raise ConfigError('--dataset-only records in the headless workers; over DDS the recorder records every topic, '
                          'so leave out one of the two.')
    check_scene(args.scene)
    args.param = mesh_overrides(args) + args.param
    work = episodes_of(args)
    if args.over_dds:
        for episode in work:
            check_new_bag_folder(episode.bag)
        write_index(args.output, collect_over_dds(args, work))
        return
    try:
        collect_as_tasks(args, work, jobs=jobs)
    except KeyboardInterrupt as exc:
        raise KeyboardInterrupt(f'interrupted; the episodes that ended are in {args.output}, and the same command '
                                'with --resume runs the rest.') from exc


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    return run_command('asr_collect', lambda: collect(with_setting_words(args)))


if __name__ == '__main__':
    sys.exit(main())
