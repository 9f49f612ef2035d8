"""The ActiveGS-style expert against random choice: more of the scene reconstructed for the same frame budget."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from asr_experiments.episode_bag import NoBag
from asr_experiments.headless import load_settings, run_episode
from asr_experiments.map_quality import completeness_accuracy
from asr_sim_bridge.sim.builtin_scenes import builtin_scene

sys.path.insert(0, str(Path(__file__).resolve().parent / 'support'))
from loop import SMALL  # noqa: E402

pytestmark = pytest.mark.slow  # whole episodes: minutes on two cores

BUDGET = 100


def completeness(policy: str, seed: int) -> float:
    settings = load_settings([*SMALL, f'sim_bridge:seed:={seed}', f'sim_bridge:frame_budget:={BUDGET}',
                              f'policy:policy:={policy}', f'policy:seed:={seed}', f'skeleton:seed:={seed}'])
    summary = run_episode(settings, sink=NoBag())
    assert summary.frames <= BUDGET
    surface = builtin_scene('two_room', seed).observable_surface_points(50_000)
    return completeness_accuracy(summary.surfels.means.detach().cpu().numpy(), surface)[0]


def test_activegs_reconstructs_more_than_random_for_the_same_budget() -> None:
    # Over five scenes of the family. Measured on seeds 0-6: the expert 0.871-0.940
    # (it often ends the episode as complete before the budget), random 0.802-0.914, the expert ahead
    # by 0.054 on average and on 6 of 7 seeds: a margin of 0.03 on average and 4 of 5 seeds holds with room.
    seeds = [0, 1, 2, 3, 4]
    expert = [completeness('activegs', seed) for seed in seeds]
    chance = [completeness('random', seed) for seed in seeds]
    print('completeness per seed: activegs', [round(c, 3) for c in expert], 'random', [round(c, 3) for c in chance])
    assert sum(expert) / len(seeds) > sum(chance) / len(seeds) + 0.03
    assert sum(e > c for e, c in zip(expert, chance)) >= 4
