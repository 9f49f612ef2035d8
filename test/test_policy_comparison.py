"""The ActiveGS-style expert against random choice: more of the scene reconstructed for the same frame budget."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from asr_mapping.metrics import completeness_accuracy
from asr_policy.episode_bag import NoBag
from asr_policy.headless import load_settings, run_episode
from asr_sim_bridge.sim.builtin_scenes import builtin_scene

sys.path.insert(0, str(Path(__file__).resolve().parent / 'support'))
from loop import SMALL  # noqa: E402

BUDGET = 100


def completeness(policy: str, seed: int) -> float:
    settings = load_settings([*SMALL, f'sim_bridge:seed:={seed}', f'sim_bridge:frame_budget:={BUDGET}',
                              f'policy:policy:={policy}', f'policy:seed:={seed}', f'skeleton:seed:={seed}'])
    summary = run_episode(settings, sink=NoBag())
    assert summary.frames <= BUDGET
    surface = builtin_scene('two_room', seed).observable_surface_points(50_000)
    return completeness_accuracy(summary.surfels.means.detach().cpu().numpy(), surface)[0]


@pytest.mark.parametrize('seed', [0, 1])
def test_activegs_reconstructs_more_than_random_for_the_same_budget(seed: int) -> None:
    expert, chance = completeness('activegs', seed), completeness('random', seed)
    print(f'seed {seed}: completeness activegs {expert:.3f}, random {chance:.3f}')
    assert expert > chance + 0.05
