"""asr_evaluate: methods x held-out test scenes x seeds in the headless runner (local workers or Ray tasks,
--engine), or over DDS in one long-lived node graph per method (--over-dds); the paper's Table I as CSV and
Markdown, with each method's paired differences from the expert (95 % intervals) in the tables and in
paired.png. An interrupted evaluation goes on with --resume and the same --output."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from asr_common.cli import run_command
from asr_common.errors import ConfigError, EpisodesFailed
from asr_experiments.engines import run_tasks
from asr_experiments.evaluation import (
    BASELINES,
    LEARNED_METHODS,
    METHODS,
    EpisodeRow,
    Job,
    check_jobs,
    episode_id,
    jobs,
    mesh_scene_notes,
    run_job,
    write_tables,
)
from asr_experiments.evaluation_dds import run_jobs_over_dds
from asr_experiments.lpips import Lpips
from asr_experiments.paired import plot_paired
from asr_experiments.progress import EpisodeBar, ProgressLog
from asr_experiments.settings import add_setting_arguments, with_setting_words
from asr_experiments.workers import add_worker_arguments, engine_place, gpus_of, jobs_of, threads_of
from asr_sim_bridge.scene_arguments import add_scene_arguments, check_scene, mesh_overrides
from asr_sim_bridge.sim.builtin_scenes import BUILTIN_SCENES, SeedFamily, seed_for


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='asr_evaluate', description=__doc__,
        epilog='Scenes are the held-out test scenes of a built-in family (seeds from 2000000 on; --family validation: '
               'the validation scenes, from 1000000 on, which tuning uses), or one mesh file. '
               'e.g. asr_evaluate --scene two_room --scenes 5 --seeds 3 --output results/two_room; '
               'asr_evaluate --scene site.obj --up-axis y --seeds 3 --output results/site')
    parser.add_argument('--methods', nargs='+', default=list(BASELINES),
                        help=f"policies to compare, of {', '.join(METHODS)} (default: the baselines)")
    parser.add_argument('--checkpoints', type=Path, default=None,
                        help=f"folder of the learned methods' model files, <method>.pt "
                             f"({', '.join(f'{m}.pt' for m in LEARNED_METHODS)}; default: the package's shipped "
                             'checkpoints folder)')
    add_scene_arguments(parser, default='two_room', scene_help=f"built-in scene family ({', '.join(BUILTIN_SCENES)}) "
                                                               'or a mesh file (.ply, .obj, .glb, .gltf)')
    parser.add_argument('--scenes', type=int, help='scenes of a built-in family, the first of --family (default 5; a '
                                                   'mesh file is one scene)')
    parser.add_argument('--family', choices=[SeedFamily.TEST.value, SeedFamily.VALIDATION.value],
                        default=SeedFamily.TEST.value, help="which seeds of a built-in family: the test scenes Table I "
                                                            "reports (default) or the validation scenes")
    parser.add_argument('--seeds', type=int, default=3, help='run seeds (policy and candidate sampling) per scene')
    parser.add_argument('--budget', type=int, help="frame budget (default: the bridge's frame_budget, 200)")
    parser.add_argument('--views', type=int, default=20, help='test views per episode')
    add_worker_arguments(parser, over_dds_help="run each method's episodes over DDS in one launch of "
                                               "explore.launch.yaml, the bridge's reset_episode between them (their "
                                               'bags, maps and launch log under OUTPUT/over_dds)')
    add_setting_arguments(parser)
    parser.add_argument('--lpips-trunk', type=Path, help='AlexNet trunk weights (LPIPS is left out without them)')
    parser.add_argument('--lpips-heads', type=Path, help='LPIPS linear heads weights')
    parser.add_argument('--output', type=Path, default=None,
                        help='folder for the tables (default: results/eval_<time>)')
    return parser


def evaluate(args: argparse.Namespace) -> None:
    unknown = [m for m in args.methods if m not in METHODS]
    if unknown:
        raise ConfigError(f"unknown method {unknown[0]!r}; choose among {', '.join(METHODS)}.")
    jobs_wanted = jobs_of(args)
    scene_seeds = scene_seeds_of(args)
    if min(len(scene_seeds), args.seeds, args.views) < 1:
        raise ConfigError('--scenes, --seeds and --views must be at least 1.')
    if (args.lpips_trunk is None) != (args.lpips_heads is None):
        raise ConfigError('LPIPS needs both --lpips-trunk and --lpips-heads.')
    overrides = ([f'sim_bridge:frame_budget:={args.budget}'] if args.budget else []) + mesh_overrides(args) + args.param
    lpips = (str(args.lpips_trunk), str(args.lpips_heads)) if args.lpips_trunk else None
    if lpips:
        Lpips.from_files(*lpips)  # unusable weights are one sentence before any episode, not a failure after each
    work = jobs(args.methods, scene=args.scene, scene_seeds=scene_seeds,
                run_seeds=range(args.seeds), overrides=overrides, views=args.views, lpips=lpips,
                checkpoints=args.checkpoints)
    check_jobs(work)  # a learned method's missing or unfit model file, before any episode
    for note in mesh_scene_notes(work[0]):  # an unusable mesh file, before any episode
        print(note, flush=True)
    if args.resume and args.output is None:
        raise ConfigError('--resume goes on with the evaluation in --output; give its folder.')
    output = args.output or Path(time.strftime('results/eval_%Y%m%d_%H%M%S'))
    builtin = args.scene in BUILTIN_SCENES
    scenes = f'{len(scene_seeds)} {args.scene} {args.family} scenes' if builtin else f"'{args.scene}'"
    what = f'{len(work)} episodes ({len(args.methods)} methods x {scenes} x {args.seeds} seeds)'
    if args.over_dds:
        print(f'{what} over DDS, one node graph per method (bags, maps and logs in {output / "over_dds"})')
        with EpisodeBar(len(work)) as bar:
            rows = list(run_jobs_over_dds(work, folder=output / 'over_dds', on_result=lambda _: bar.update()))
        failed = []
    else:
        try:
            rows, failed = evaluate_as_tasks(args, work, output=output, processes=jobs_wanted, what=what)
        except KeyboardInterrupt as exc:
            raise KeyboardInterrupt(f'interrupted; the episodes that ended are in {output / "progress.jsonl"}, '
                                    f'and the same command with --resume --output {output} runs the rest.') from exc
    rows.sort(key=lambda r: args.methods.index(r.method))  # the table in the order asked for, whichever ended first
    files = write_tables(rows, output)
    print(files[2].read_text(), end='')
    plot = plot_paired(rows, output / 'paired.png')  # None without the expert's episodes beside another method's
    print(f"Tables: {', '.join(str(f) for f in files)}" + (f'; paired differences from the expert: {plot}' if plot
                                                           else ''))
    if failed:
        (output / 'failed.json').write_text(json.dumps(failed, indent=2) + '\n')
        raise EpisodesFailed(f"{len(failed)} of {len(work)} episodes failed ({failed[0]['id']}: {failed[0]['error']}) "
                             f"and are left out of the tables; {output / 'failed.json'} lists each, and --resume "
                             'runs them again.')


def scene_seeds_of(args: argparse.Namespace) -> list[int]:
    """The first seeds of --family of a built-in scene (none for --scenes below 1), or the one seed of a mesh file."""
    check_scene(args.scene)
    if args.scene not in BUILTIN_SCENES:
        if args.scenes not in (None, 1):
            raise ConfigError(f"a mesh file is one scene: --scenes {args.scenes} applies to built-in families only.")
        return [0]
    return [seed_for(SeedFamily(args.family), i) for i in range(5 if args.scenes is None else args.scenes)]


def evaluate_as_tasks(args: argparse.Namespace, work: list[Job], *, output: Path, processes: int,
                      what: str) -> tuple[list[EpisodeRow], list[dict]]:
    """The episodes not done yet on the chosen engine; every episode's row and the failures' lines."""
    progress = ProgressLog(output, resume=args.resume)
    done = progress.succeeded()
    todo = [job for job in work if episode_id(job) not in done]
    threads, gpus = threads_of(args, processes), gpus_of(list(work[0].overrides))
    print(f'{what} {engine_place(args, processes)} of {threads} threads'
          + (f', {len(work) - len(todo)} done already' if done else ''), flush=True)
    outcomes = run_tasks(run_job, todo, engine=args.engine, processes=processes, threads=threads,
                         retries=args.retries, address=args.ray_address, gpus=gpus)
    with EpisodeBar(len(work), done=len(work) - len(todo)) as bar:
        for outcome in outcomes:
            key = episode_id(outcome.item)
            progress.append({'id': key, 'error': outcome.error, 'tries': outcome.tries} if outcome.error
                            else {'id': key, **outcome.result._asdict()})
            bar.update(failed=bool(outcome.error))
            row = outcome.result
            print(f'{key}: ' + (f'failed after {outcome.tries} tries: {outcome.error}' if outcome.error else
                                f'{row.frames} frames, PSNR {row.psnr:.2f} dB, completeness {row.completeness:.3f}'),
                  flush=True)
    lines = [progress.lines[episode_id(job)] for job in work]
    rows = [EpisodeRow(**{k: v for k, v in line.items() if k != 'id'}) for line in lines if not line.get('error')]
    return rows, [line for line in lines if line.get('error')]


def arguments(argv: list[str] | None = None) -> argparse.Namespace:
    """asr_evaluate's options from ``argv`` (default: the command line), as ``evaluate`` takes them."""
    return with_setting_words(_parser().parse_args(argv))


def main(argv: list[str] | None = None) -> int:
    args = arguments(argv)
    return run_command('asr_evaluate', lambda: evaluate(args))


if __name__ == '__main__':
    sys.exit(main())
