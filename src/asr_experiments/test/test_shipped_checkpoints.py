"""The shipped model files: one per learned method, each fit for its method, small, and able to run an episode."""

from __future__ import annotations

import numpy as np
import pytest

from asr_experiments.episode_bag import NoBag
from asr_experiments.evaluation import LEARNED_METHODS, check_jobs, job_settings, jobs
from asr_experiments.headless import run_episode
from asr_policy.learned.model_file import read_checkpoint
from asr_policy.learned.shipped import shipped_checkpoints
from asr_sim_bridge.sim.builtin_scenes import BUILTIN_SCENES, SeedFamily, family_of

SHIPPED_MAX_BYTES = 4 * 1024 * 1024


@pytest.mark.parametrize('method', list(LEARNED_METHODS))
def test_each_learned_method_ships_a_small_policy_file_that_fits_it(method: str) -> None:
    path = shipped_checkpoints() / f'{method}.pt'
    assert path.is_file(), f'{path} is not shipped'
    assert path.stat().st_size < SHIPPED_MAX_BYTES
    _, checkpoint = read_checkpoint(path)
    assert not checkpoint.resumable and checkpoint.step > 0
    assert checkpoint.graph_kind == ('voronoi2d' if method == 'learned_no_topology' else 'skeleton3d')
    scenes = [source.rpartition(':') for source in checkpoint.sources]
    assert scenes and all(scene in BUILTIN_SCENES and family_of(int(seed)) is SeedFamily.TRAIN
                          for scene, _, seed in scenes)  # training scenes of the built-in families only
    check_jobs(jobs([method], scene='two_room', scene_seeds=[1_000_000], run_seeds=[0]))  # flags fit the method


def test_the_shipped_model_runs_a_short_episode_choosing_reachable_viewpoints() -> None:
    job, = jobs(['learned'], scene='two_room', scene_seeds=[1_000_000], run_seeds=[0],
                overrides=('sim_bridge:frame_budget:=12', 'profile:=reduced'))
    summary = run_episode(job_settings(job), sink=NoBag())
    assert summary.policy == 'learned' and summary.frames > 1 and summary.path_length > 0
    chosen = [r for r in summary.records if r.chosen_candidate >= 0]
    assert chosen and all(np.isfinite(r.candidate_scores[r.chosen_candidate]) for r in chosen)
    assert all(r.candidate_scores[r.chosen_candidate] == max(r.candidate_scores) for r in chosen)


def test_an_installed_folder_without_models_does_not_hide_the_shipped_ones(tmp_path, monkeypatch) -> None:
    from asr_policy.learned import shipped  # noqa: PLC0415 - the module whose package_share is replaced

    (tmp_path / 'checkpoints').mkdir()  # what an install from before the models were added holds
    monkeypatch.setattr(shipped, 'package_share', lambda package: tmp_path)
    assert (shipped_checkpoints() / 'learned.pt').is_file()
    (tmp_path / 'checkpoints' / 'learned.pt').write_bytes(b'')
    assert shipped_checkpoints() == tmp_path / 'checkpoints'
