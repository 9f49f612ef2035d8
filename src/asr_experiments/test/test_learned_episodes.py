"""The learned policy in whole episodes: the headless runner and the evaluation refuse a bad model file at
start-up, and a short headless episode with an untrained model records its decisions."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from asr_experiments.episode_bag import NoBag
from asr_experiments.evaluate_cli import main as evaluate_main
from asr_experiments.evaluation import check_jobs, jobs
from asr_experiments.headless import episode_policy, load_settings, run_episode
from asr_experiments.headless_cli import main as headless_main
from asr_policy.policies import GraphKindError

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / 'asr_policy' / 'test'))
from learned_models import save_model  # noqa: E402

SMALL = ['profile:=reduced', 'sim_bridge:scene:=two_room', 'sim_bridge:frame_budget:=12']


def test_a_model_of_another_graph_kind_is_refused_before_the_episode(tmp_path: Path) -> None:
    save_model(tmp_path / 'model.pt', injection=False)
    learned = ['policy:policy:=learned', f'policy:checkpoint:={tmp_path / "model.pt"}']
    assert episode_policy(load_settings(learned)).graph_kind == 'skeleton3d'
    with pytest.raises(GraphKindError, match='trained on skeleton3d graphs, but the skeleton makes voronoi2d'):
        episode_policy(load_settings([*learned, 'skeleton:graph_kind:=voronoi2d']))


def test_the_learned_policy_without_a_model_file_runs_the_shipped_full_model() -> None:
    policy = episode_policy(load_settings(['policy:policy:=learned']))
    assert Path(policy.source).name == 'learned.pt' and policy.graph_kind == 'skeleton3d'


def test_the_headless_runner_exits_2_at_start_up_for_a_bad_model_file(tmp_path: Path, capsys) -> None:
    bag = tmp_path / 'bag'
    assert headless_main(['--param', 'policy:policy:=learned', '--param', 'policy:checkpoint:=/nonexistent',
                          '--budget', '2', '--output', str(bag)]) == 2
    missing = capsys.readouterr().err
    assert len(missing.strip().splitlines()) == 1, missing
    assert "asr_headless: The model file '/nonexistent' does not exist." in missing
    save_model(tmp_path / 'model.pt', injection=False)
    assert headless_main(['--param', 'policy:policy:=learned', '--param', f'policy:checkpoint:={tmp_path / "model.pt"}',
                          '--param', 'skeleton:graph_kind:=voronoi2d', '--budget', '2', '--output', str(bag)]) == 2
    voronoi = capsys.readouterr().err
    assert len(voronoi.strip().splitlines()) == 1 and 'was trained on skeleton3d graphs' in voronoi, voronoi
    assert not bag.exists()  # refused before the bag was made


def test_a_short_headless_episode_with_the_learned_policy_records_its_decisions(tmp_path: Path) -> None:
    save_model(tmp_path / 'model.pt', injection=True)
    settings = load_settings([*SMALL, 'policy:policy:=learned', f'policy:checkpoint:={tmp_path / "model.pt"}'])
    summary = run_episode(settings, sink=NoBag())
    assert summary.policy == 'learned' and 'frame budget' in summary.ending and summary.frames <= 12
    assert summary.steps >= 2 and len(summary.records) >= 1
    for record in summary.records:
        assert record.policy == 'learned' and record.chosen_candidate >= 0
        assert np.isfinite(record.candidate_scores[record.chosen_candidate])
        assert record.candidate_scores[record.chosen_candidate] == max(record.candidate_scores)


def test_the_evaluation_refuses_a_learned_method_whose_model_file_is_missing_or_does_not_fit(
        tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    fitting = {'learned': {}, 'learned_no_injection': {'injection': False},
               'learned_no_topology': {'graph_kind': 'voronoi2d'}, 'learned_no_mmd': {'mmd': False}}
    (tmp_path / 'good').mkdir()
    (tmp_path / 'swapped').mkdir()
    for method, kind in fitting.items():
        save_model(tmp_path / 'good' / f'{method}.pt', injection=kind.get('injection', True),
                   graph_kind=kind.get('graph_kind', 'skeleton3d'), mmd=kind.get('mmd', True))
    work = jobs([*fitting, 'activegs'], scene='two_room', scene_seeds=[1_000_000], run_seeds=[0],
                checkpoints=tmp_path / 'good')
    check_jobs(work)  # every file fits its method
    assert any('skeleton:graph_kind:=voronoi2d' in j.overrides for j in work if j.method == 'learned_no_topology')
    for method in fitting:  # each method given the full model instead
        save_model(tmp_path / 'swapped' / f'{method}.pt', injection=True)
    cases = [('learned', tmp_path / 'none', "needs the model file '"),
             ('learned_no_injection', tmp_path / 'swapped', 'needs a model trained without BEV injection'),
             ('learned_no_topology', tmp_path / 'swapped', 'was trained on skeleton3d graphs'),
             ('learned_no_mmd', tmp_path / 'swapped', 'needs a model trained without the MMD term')]
    for method, folder, phrase in cases:
        assert evaluate_main(['--methods', method, '--checkpoints', str(folder), '--family', 'validation',
                              '--scenes', '1', '--seeds', '1', '--output', str(tmp_path / 'results')]) == 2
        error = capsys.readouterr().err
        assert phrase in error and len(error.strip().splitlines()) == 1, error
    assert not (tmp_path / 'results').exists()  # refused before any episode
