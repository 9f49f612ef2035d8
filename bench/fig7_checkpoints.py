"""The paper's Fig. 7: return and path length of the checkpoints along training, with and without MMD.

Each ``--selection LABEL:FOLDER`` is an asr_select output: its steps' validation episodes
(``step_<step>/episodes.csv``) are read, not run again. Each ``--run LABEL:METHOD:FOLDER`` is an
asr_train output folder whose ``checkpoint_<step>.pt`` files (``--steps``) are run as ``METHOD``
(``learned`` for the run with the MMD term, ``learned_no_mmd`` without) on validation scenes
(never Table I's test scenes: they are held out here), with the same settings as asr_evaluate.
``--expert`` adds the expert on the same episodes as a reference line. ``--final-from`` takes the
final models' episodes (and the expert's) from the ``episodes.csv`` of an ``asr_evaluate --family
validation`` run with the same settings instead of running them again; it is read once the
checkpoints' episodes are done, so that evaluation may still be running when this starts.
``--replot`` runs nothing and plots the ``checkpoints.csv`` of an earlier run (and the selections)
again. Writes ``checkpoints.csv`` (the episodes run), ``episodes.csv`` (with the read ones) and
``fig7.png`` (means, each episode a dot) to ``--output``.

    source scripts/env.sh && python bench/fig7_checkpoints.py \\
        --selection 'with MMD:runs/checkpoints/select/learned' \\
        --selection 'without MMD:runs/checkpoints/select/learned_no_mmd' \\
        --scene apartment --scenes 6 --budget 400 --views 10 --expert --reduced --output results/fig7
"""

from __future__ import annotations

import argparse
import csv
import os
import sys
import tempfile
from pathlib import Path
from typing import NamedTuple

import numpy as np
from matplotlib.figure import Figure
from tqdm import tqdm

from asr_common.errors import ConfigError
from asr_experiments.evaluation import (
    LEARNED_METHODS,
    EpisodeRow,
    Job,
    check_jobs,
    jobs,
    read_episodes,
    row_of_csv,
    run_job,
)
from asr_experiments.workers import default_threads, in_workers
from asr_policy.learned.model_file import read_checkpoint
from asr_sim_bridge.sim.builtin_scenes import BUILTIN_SCENES, HOLD_OUT_VARIABLE, SeedFamily, seed_for

REDUCED = ('profile:=reduced',)
EXPERT = 'expert (activegs)'


class Run(NamedTuple):
    label: str
    method: str
    folder: Path


class Tagged(NamedTuple):
    label: str
    step: int  # 0 for the expert
    job: Job | None  # None for an episode read from a CSV


def parse_run(text: str) -> Run:
    """LABEL:METHOD:FOLDER, METHOD one of the learned methods."""
    parts = text.split(':', 2)
    if len(parts) != 3 or parts[1] not in LEARNED_METHODS:
        raise argparse.ArgumentTypeError(f"'{text}' is not LABEL:METHOD:FOLDER with METHOD one of "
                                         f"{', '.join(LEARNED_METHODS)}")
    return Run(parts[0], parts[1], Path(parts[2]))


def parse_selection(text: str) -> tuple[str, Path]:
    """LABEL:FOLDER, FOLDER an asr_select output."""
    label, _, folder = text.partition(':')
    if not label or not folder:
        raise argparse.ArgumentTypeError(f"'{text}' is not LABEL:FOLDER")
    return label, Path(folder)


def selection_rows(args: argparse.Namespace) -> list[tuple[Tagged, EpisodeRow]]:
    """The episodes asr_select ran for each step (OUTPUT/step_<step>/episodes.csv), on the figure's scenes and seeds."""
    scenes = {seed_for(SeedFamily.VALIDATION, i) for i in range(args.scenes)}
    out = []
    for label, folder in args.selection:
        steps = sorted(int(step.name.removeprefix('step_')) for step in folder.glob('step_*')
                       if (step / 'episodes.csv').is_file())
        if not steps:
            raise ConfigError(f"'{folder}' holds no step_<step>/episodes.csv of asr_select.")
        for step in steps:
            rows = read_episodes(folder / f'step_{step}' / 'episodes.csv')
            if {r.scene for r in rows} != {args.scene} or {r.scene_seed for r in rows} != scenes:
                raise ConfigError(f"'{folder}/step_{step}' ran other scenes than the figure's {args.scenes} "
                                  f'{args.scene} validation scenes; give its --scene and --scenes.')
            out += [(Tagged(label, step, None), row) for row in rows if row.run_seed < args.seeds]
    return out


def run_tagged(item: Tagged) -> tuple[Tagged, EpisodeRow]:
    return item, run_job(item.job)


def tagged_jobs(args: argparse.Namespace, links: Path) -> list[Tagged]:
    """Every (run, step) checkpoint on every validation scene, each through a folder holding it as <method>.pt."""
    overrides = [f'sim_bridge:frame_budget:={args.budget}', *(REDUCED if args.reduced else ()), *args.param]
    common = dict(scene=args.scene, scene_seeds=[seed_for(SeedFamily.VALIDATION, i) for i in range(args.scenes)],
                  run_seeds=range(args.seeds), overrides=overrides, views=args.views)
    out = []
    for index, run in enumerate(args.run):
        for step in args.steps:
            model = run.folder / f'checkpoint_{step}.pt'
            if not model.is_file():
                raise ConfigError(f"Run '{run.label}' has no checkpoint '{model}'.")
            folder = links / f'{index}_{step}'
            folder.mkdir()
            (folder / f'{run.method}.pt').symlink_to(model.absolute())
            out += [Tagged(run.label, step, job) for job in jobs([run.method], checkpoints=folder, **common)]
    if args.expert and args.final_from is None:
        out += [Tagged(EXPERT, 0, job) for job in jobs(['activegs'], **common)]
    check_jobs([t.job for t in out])
    return out


def final_rows(args: argparse.Namespace) -> list[tuple[Tagged, EpisodeRow]]:
    """The final models' episodes on the figure's scenes and seeds, from ``--final-from``, at each run's last step."""
    if args.final_from is None:
        return []
    if not args.final_from.is_file():
        raise ConfigError(f"The episodes file '{args.final_from}' does not exist.")
    scenes = {seed_for(SeedFamily.VALIDATION, i) for i in range(args.scenes)}
    with args.final_from.open(newline='') as handle:
        table = list(csv.DictReader(handle))
    wanted = [(run.label, run.method, read_checkpoint(run.folder / 'model.pt')[1].step) for run in args.run]
    wanted += [(EXPERT, 'activegs', 0)] if args.expert else []
    out = []
    for label, method, step in wanted:
        mine = [line for line in table if line['method'] == method and int(line['scene_seed']) in scenes
                and int(line['run_seed']) < args.seeds]
        if not mine:
            raise ConfigError(f"'{args.final_from}' holds no episode of {method} on the figure's scenes.")
        out += [(Tagged(label, step, None), row_of_csv(line)) for line in mine]
    return out


def write_rows(results: list[tuple[Tagged, EpisodeRow]], path: Path) -> None:
    with path.open('w', newline='') as handle:
        writer = csv.writer(handle)
        writer.writerow(('run', 'step', *EpisodeRow._fields))
        for tag, row in sorted(results, key=lambda r: (r[0].label, r[0].step, r[1].scene_seed, r[1].run_seed)):
            writer.writerow((tag.label, tag.step, *row))


def plot(results: list[tuple[Tagged, EpisodeRow]], path: Path) -> None:
    """Two panels, return and path length against the training step; the expert as a dashed line."""
    figure = Figure(figsize=(11, 4.2), layout='constrained')
    panels = figure.subplots(1, 2)
    labels = list(dict.fromkeys(tag.label for tag, _ in results))
    for panel, field, title in zip(panels, ('episode_return', 'path_length'), ('return', 'path length (m)')):
        for colour, label in zip(('tab:blue', 'tab:orange', 'tab:green', 'tab:red'), labels):
            mine = [(tag.step, getattr(row, field)) for tag, row in results if tag.label == label]
            if label == EXPERT:
                panel.axhline(np.mean([v for _, v in mine]), color='grey', linestyle='--', label=label)
                continue
            steps = sorted({s for s, _ in mine})
            panel.plot(steps, [np.mean([v for s, v in mine if s == step]) for step in steps], 'o-', color=colour,
                       label=label)
            panel.scatter([s for s, _ in mine], [v for _, v in mine], color=colour, alpha=0.3, s=12)
        panel.set_xlabel('training step')
        panel.set_title(title)
    panels[0].legend(fontsize='small')
    figure.savefig(path, dpi=100)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--run', type=parse_run, action='append', default=[], metavar='LABEL:METHOD:FOLDER',
                        help="an asr_train folder whose checkpoints (--steps) are run")
    parser.add_argument('--selection', type=parse_selection, action='append', default=[], metavar='LABEL:FOLDER',
                        help="an asr_select folder whose steps' validation episodes are read, not run again")
    parser.add_argument('--steps', type=int, nargs='+', default=[], help='checkpoint steps to run (with --run)')
    parser.add_argument('--scene', default='two_room', choices=BUILTIN_SCENES)
    parser.add_argument('--scenes', type=int, default=3, help='validation scenes (seeds from 1000000 on)')
    parser.add_argument('--seeds', type=int, default=1, help='run seeds per scene')
    parser.add_argument('--budget', type=int, default=160, help='frame budget')
    parser.add_argument('--views', type=int, default=10, help='test views per episode')
    parser.add_argument('--reduced', action='store_true', help='64x64 frames, one Adam step, 16x16 scoring')
    parser.add_argument('--param', action='append', default=[], metavar='NODE:NAME:=VALUE')
    parser.add_argument('--final-from', type=Path, help="asr_evaluate's episodes.csv with the final models' episodes")
    parser.add_argument('--replot', action='store_true',
                        help="run nothing: plot the output folder's checkpoints.csv (and --final-from) again")
    parser.add_argument('--expert', action='store_true', help='the expert on the same episodes, as a reference')
    parser.add_argument('--jobs', type=int, default=2)
    parser.add_argument('--threads', type=int, default=0)
    parser.add_argument('--output', type=Path, required=True)
    return parser


def read_rows(path: Path) -> list[tuple[Tagged, EpisodeRow]]:
    """The rows ``write_rows`` wrote."""
    with path.open(newline='') as handle:
        return [(Tagged(line['run'], int(line['step']), None), row_of_csv(line)) for line in csv.DictReader(handle)]


def run_checkpoints(args: argparse.Namespace) -> list[tuple[Tagged, EpisodeRow]]:
    """The checkpoints' episodes, run now (or, with --replot, as the last run wrote them)."""
    ran = args.output / 'checkpoints.csv'
    if args.replot:
        if not ran.is_file():
            raise ConfigError(f"--replot needs '{ran}' from an earlier run.")
        return read_rows(ran)
    with tempfile.TemporaryDirectory() as links:
        work = tagged_jobs(args, Path(links))
        threads = args.threads or default_threads(args.jobs)
        results = list(tqdm(in_workers(run_tagged, work, processes=args.jobs, threads=threads), total=len(work),
                            desc='episodes', unit='episode'))
    write_rows(results, ran)
    return results


def main() -> int:
    args = _parser().parse_args()
    os.environ[HOLD_OUT_VARIABLE] = '1'  # checkpoints are compared here: never on Table I's test scenes
    args.output.mkdir(parents=True, exist_ok=True)
    try:
        if not args.run and not args.selection:
            raise ConfigError('Give a training to run (--run) or a selection to read (--selection).')
        if bool(args.run) != bool(args.steps):
            raise ConfigError('--run and --steps go together: the steps of each training to run.')
        read = selection_rows(args)  # before anything runs, so that a wrong folder costs nothing
        results = run_checkpoints(args) + read
        results += final_rows(args)  # read after the run, so that Table I may still be running when it starts
    except ConfigError as error:
        print(f'fig7_checkpoints: {error}', file=sys.stderr)
        return 2
    write_rows(results, args.output / 'episodes.csv')
    plot(results, args.output / 'fig7.png')
    for label in dict.fromkeys(tag.label for tag, _ in results):
        for step in sorted({tag.step for tag, _ in results if tag.label == label}):
            rows = [row for tag, row in results if tag.label == label and tag.step == step]
            done = sum(r.complete for r in rows)
            print(f'{label:>18} step {step:>5}: return {np.mean([r.episode_return for r in rows]):7.1f}, '
                  f'path {np.mean([r.path_length for r in rows]):6.2f} m, completeness '
                  f'{np.mean([r.completeness for r in rows]):.3f}, complete {done}/{len(rows)}')
    print(f"Figure: {args.output / 'fig7.png'}")
    return 0


if __name__ == '__main__':
    sys.exit(main())
