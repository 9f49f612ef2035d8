"""The FisherRF-style row of Table I: asr_evaluate's fisherrf method has the skeleton ask for the information gain,
and its episode runs and is measured like every other method's (test_policies.py checks how it scores)."""

from __future__ import annotations

import numpy as np

from asr_experiments.episode_bag import NoBag
from asr_experiments.evaluation import BASELINES, job_settings, jobs, run_job
from asr_experiments.headless import episode_policy, run_episode
from asr_sim_bridge.sim.builtin_scenes import SeedFamily, seed_for

SHORT = ('sim_bridge:frame_budget:=10', 'profile:=reduced')


def test_fisherrf_is_a_baseline_whose_skeleton_asks_for_the_information_gain() -> None:
    assert 'fisherrf' in BASELINES
    job, = jobs(['fisherrf'], scene='two_room', scene_seeds=[seed_for(SeedFamily.VALIDATION, 0)], run_seeds=[0],
                overrides=SHORT)
    settings = job_settings(job)
    assert settings.skeleton['information_gain'] is True and settings.policy['policy'] == 'fisherrf'
    assert episode_policy(settings).name == 'fisherrf'


def test_a_fisherrf_episode_takes_its_best_scored_candidates_and_gives_a_table_row() -> None:
    job, = jobs(['fisherrf'], scene='two_room', scene_seeds=[seed_for(SeedFamily.VALIDATION, 0)], run_seeds=[0],
                overrides=SHORT)
    summary = run_episode(job_settings(job), sink=NoBag())
    chosen = [r for r in summary.records if r.chosen_candidate >= 0]
    assert summary.policy == 'fisherrf' and summary.frames > 1 and chosen
    assert all(np.isfinite(r.candidate_scores[r.chosen_candidate]) for r in chosen)
    assert all(r.candidate_scores[r.chosen_candidate] == max(r.candidate_scores) for r in chosen)
    row = run_job(job)
    assert row.method == 'fisherrf' and row.frames == summary.frames and row.decision_time > 0
    assert 0 < row.completeness <= 1 and row.psnr > 0
