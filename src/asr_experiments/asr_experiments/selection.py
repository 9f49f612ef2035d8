"""Which training step to ship: the checkpoints' closed-loop episodes on validation scenes, and the rule.

The cross entropy on held-out transitions says little about how a policy explores, so each
checkpoint is run as the policy, on the same validation episodes, and the step is chosen by the
two numbers Table I compares: completeness and path length. Of the steps whose mean completeness
lies within ``tolerance`` of the best step's, the one with the shortest mean path wins (the earliest
on a tie), as a policy that maps as much along a shorter path is what the method is for.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import NamedTuple

from asr_common.errors import ConfigError
from asr_experiments.evaluation import EpisodeRow
from asr_experiments.paired import Interval, mean_interval

TOLERANCE = 0.02  # completeness: the half-width of Table I's "equal completeness"


class StepResult(NamedTuple):
    """One checkpoint's validation episodes: their count, completed ones, and the two means with 95 % intervals."""

    step: int
    episodes: int
    complete: int
    path_length: Interval
    completeness: Interval


class Selection(NamedTuple):
    """The chosen step, the sentence saying why, every step's result and the episodes they ran."""

    step: int
    why: str
    results: tuple[StepResult, ...]
    episodes: tuple[str, ...]  # scene:scene_seed:run_seed of each validation episode


def _episode(row: EpisodeRow) -> str:
    return f'{row.scene}:{row.scene_seed}:{row.run_seed}'


def step_results(rows_by_step: Mapping[int, Sequence[EpisodeRow]]) -> tuple[tuple[StepResult, ...], tuple[str, ...]]:
    """Each step's result, in step order, and the episodes; ConfigError unless every step ran the same ones."""
    if not rows_by_step:
        raise ConfigError('No checkpoint was run: there is no step to choose.')
    episodes = {step: sorted(_episode(row) for row in rows) for step, rows in rows_by_step.items()}
    first = min(episodes)
    for step, mine in episodes.items():
        if not mine:
            raise ConfigError(f'Step {step} has no validation episode.')
        if mine != episodes[first]:
            raise ConfigError(f'Steps {first} and {step} ran different validation episodes; '
                              'each step must run the same ones.')
    results = tuple(StepResult(step, len(rows), sum(row.complete for row in rows),
                               mean_interval([row.path_length for row in rows]),
                               mean_interval([row.completeness for row in rows]))
                    for step, rows in sorted(rows_by_step.items()))
    return results, tuple(episodes[first])


def choose(rows_by_step: Mapping[int, Sequence[EpisodeRow]], *, tolerance: float = TOLERANCE) -> Selection:
    """The shortest mean path among the steps within ``tolerance`` of the best mean completeness."""
    if tolerance < 0:
        raise ConfigError(f'The completeness tolerance must be at least 0, not {tolerance}.')
    results, episodes = step_results(rows_by_step)
    best = max(result.completeness.mean for result in results)
    near = [result for result in results if result.completeness.mean >= best - tolerance]
    chosen = min(near, key=lambda result: (result.path_length.mean, result.step))
    why = (f'step {chosen.step}: the shortest mean path ({chosen.path_length.mean:.2f} m) of the '
           f'{len(near)} of {len(results)} steps whose mean completeness is within {tolerance:g} of the best '
           f'({best:.3f}), over {len(episodes)} validation episodes')
    return Selection(chosen.step, why, results, episodes)


def selection_record(selection: Selection, *, tolerance: float = TOLERANCE) -> dict:
    """What a model file keeps of the selection: plain values, as ``torch.load(weights_only=True)`` reads them."""
    return {
        'step': selection.step,
        'why': selection.why,
        'rule': f'shortest mean path within {tolerance:g} of the best mean completeness',
        'episodes': list(selection.episodes),
        'results': [{'step': r.step, 'episodes': r.episodes, 'complete': r.complete,
                     'path_length': r.path_length.mean, 'path_length_ci95': r.path_length.half,
                     'completeness': r.completeness.mean, 'completeness_ci95': r.completeness.half}
                    for r in selection.results],
    }
