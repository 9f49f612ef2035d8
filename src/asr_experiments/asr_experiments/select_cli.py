"""asr_select: run a training's checkpoints as the policy on validation scenes, and ship the step the rule picks.

Each step's episodes are one asr_evaluate run on the validation scenes (--family validation) in
OUTPUT/step_<step>, so a stopped selection goes on with --resume. Of the steps whose mean
completeness is within --tolerance of the best one's, the shortest mean path wins
(asr_experiments.selection). OUTPUT/policy.pt is that checkpoint's policy file with the
selection written in: the validation episodes, every step's result, the rule and why that step.
OUTPUT also gets selection.csv and selection.png (both means against the step, with their 95 % intervals).
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import re
from pathlib import Path

from matplotlib.figure import Figure

from asr_common.cli import run_command
from asr_common.errors import ConfigError
from asr_experiments import evaluate_cli
from asr_experiments.evaluation import LEARNED_METHODS, EpisodeRow, read_episodes
from asr_experiments.selection import TOLERANCE, Selection, choose, selection_record
from asr_experiments.settings import add_setting_arguments
from asr_policy.learned.model_file import policy_state, read_checkpoint, write_state
from asr_sim_bridge.sim.builtin_scenes import BUILTIN_SCENES, HOLD_OUT_VARIABLE

CHECKPOINT = re.compile(r'checkpoint_(\d+)\.pt')


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='asr_select', description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog='e.g. asr_select runs/train/learned --method learned --scene apartment --scenes 5 --budget 300 '
               '--profile reduced --output runs/select/learned')
    parser.add_argument('training', type=Path, help="asr_train's output folder, with its checkpoint_<step>.pt files")
    parser.add_argument('--method', choices=list(LEARNED_METHODS), default='learned',
                        help='the learned method the checkpoints are run as (default: %(default)s)')
    parser.add_argument('--steps', type=int, nargs='+', help='the steps to run (default: every checkpoint_<step>.pt)')
    parser.add_argument('--scene', choices=BUILTIN_SCENES, default='two_room', help='built-in scene family')
    parser.add_argument('--scenes', type=int, default=5, help='validation scenes, from seed 1000000 on (default 5)')
    parser.add_argument('--seeds', type=int, default=1, help='run seeds per scene (default 1)')
    parser.add_argument('--budget', type=int, help="frame budget (default: the bridge's frame_budget, 200)")
    parser.add_argument('--views', type=int, default=10, help='test views per episode (default 10)')
    parser.add_argument('--tolerance', type=float, default=TOLERANCE,
                        help='how far below the best mean completeness a step may be (default: %(default)s)')
    parser.add_argument('--jobs', type=int, default=2, help='episodes at a time (default 2)')
    parser.add_argument('--threads', type=int, help='threads per episode (default: the cores shared out)')
    parser.add_argument('--resume', action='store_true', help='go on with the selection in --output')
    add_setting_arguments(parser)
    parser.add_argument('--output', type=Path, required=True, help='folder for the steps, the tables and policy.pt')
    return parser


def checkpoint_steps(training: Path, steps: list[int] | None) -> list[int]:
    """The steps asked for, each with its checkpoint file, or every checkpoint's step; ConfigError otherwise."""
    if not training.is_dir():
        raise ConfigError(f"The training folder '{training}' does not exist.")
    found = sorted(int(m.group(1)) for p in training.iterdir() if (m := CHECKPOINT.fullmatch(p.name)))
    if steps is None:
        if not found:
            raise ConfigError(f"'{training}' holds no checkpoint_<step>.pt file.")
        return found
    missing = [step for step in steps if step not in found]
    if missing:
        raise ConfigError(f"'{training}' has no checkpoint_{missing[0]}.pt (it has steps {found or 'none'}).")
    return sorted(set(steps))


def evaluate_step(args: argparse.Namespace, step: int) -> list[EpisodeRow]:
    """The step's validation episodes, run (or resumed) by asr_evaluate in OUTPUT/step_<step>."""
    folder = args.output / f'step_{step}'
    models = folder / 'models'
    models.mkdir(parents=True, exist_ok=True)
    link, model = models / f'{args.method}.pt', (args.training / f'checkpoint_{step}.pt').absolute()
    if not link.is_symlink():
        link.symlink_to(model)
    elif link.resolve() != model.resolve():
        raise ConfigError(f"'{folder}' ran {link.resolve()}, not {model}: resume a selection with its own "
                          'training folder and method, or choose another output.')
    argv = ['--methods', args.method, '--checkpoints', str(models), '--scene', args.scene,
            '--scenes', str(args.scenes), '--family', 'validation', '--seeds', str(args.seeds),
            '--views', str(args.views), '--jobs', str(args.jobs), '--output', str(folder)]
    argv += ['--budget', str(args.budget)] if args.budget else []
    argv += ['--threads', str(args.threads)] if args.threads else []
    argv += ['--resume'] if args.resume and (folder / 'progress.jsonl').is_file() else []
    argv += [w for name in ('profile', 'mode') if getattr(args, name) for w in (f'--{name}', getattr(args, name))]
    argv += [w for word in args.param for w in ('--param', word)]
    print(f'Step {step}: {args.method} on {args.scenes} {args.scene} validation scenes x {args.seeds} seeds',
          flush=True)
    try:
        evaluate_cli.evaluate(evaluate_cli.arguments(argv))  # its errors are this command's
    except KeyboardInterrupt as exc:
        raise KeyboardInterrupt(f'interrupted at step {step}; the same command with --resume runs the rest of the '
                                f'selection in {args.output}.') from exc
    return read_episodes(folder / 'episodes.csv')


def write_selection(selection: Selection, folder: Path) -> tuple[Path, Path]:
    """selection.csv (a row per step) and selection.png (completeness and path against the step)."""
    table = folder / 'selection.csv'
    with table.open('w', newline='') as handle:
        writer = csv.writer(handle)
        writer.writerow(('step', 'episodes', 'complete', 'path_length', 'path_length_ci95', 'completeness',
                         'completeness_ci95', 'chosen'))
        for r in selection.results:
            writer.writerow((r.step, r.episodes, r.complete, r.path_length.mean, r.path_length.half,
                             r.completeness.mean, r.completeness.half, r.step == selection.step))
    figure = Figure(figsize=(10, 4), layout='constrained')
    for panel, field, title in zip(figure.subplots(1, 2), ('completeness', 'path_length'),
                                   ('completeness', 'path length (m)')):
        steps = [r.step for r in selection.results]
        values = [getattr(r, field) for r in selection.results]
        halves = [v.half if math.isfinite(v.half) else 0.0 for v in values]  # one episode has no interval
        panel.errorbar(steps, [v.mean for v in values], yerr=halves, fmt='o-', capsize=3)
        panel.axvline(selection.step, color='grey', linestyle='--', label=f'chosen: step {selection.step}')
        panel.set_xlabel('training step')
        panel.set_title(f'{title}, mean and 95 % interval')
        panel.legend(fontsize='small')
    plot = folder / 'selection.png'
    figure.savefig(plot, dpi=100)
    return table, plot


def select(args: argparse.Namespace) -> None:
    if min(args.scenes, args.seeds, args.views, args.jobs) < 1:
        raise ConfigError('--scenes, --seeds, --views and --jobs must be at least 1.')
    steps = checkpoint_steps(args.training, args.steps)
    os.environ[HOLD_OUT_VARIABLE] = '1'  # a step is chosen here: never on Table I's test scenes
    args.output.mkdir(parents=True, exist_ok=True)
    rows = {step: evaluate_step(args, step) for step in steps}
    selection = choose(rows, tolerance=args.tolerance)
    state, _ = read_checkpoint(args.training / f'checkpoint_{selection.step}.pt')
    shipped = {**policy_state(state), 'selection': selection_record(selection, tolerance=args.tolerance)}
    write_state(args.output / 'policy.pt', shipped)
    table, plot = write_selection(selection, args.output)
    print(f'Chose {selection.why}.\nPolicy file: {args.output / "policy.pt"}; steps: {table}, {plot}')


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    return run_command('asr_select', lambda: select(args))
