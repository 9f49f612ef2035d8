"""The closed loop over real DDS with the learned policy: the node loads the model file at start-up and
decides every step of a short two-room episode with it."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from asr_policy.learned.network import NetworkConfig
from asr_policy.learned.training import Rngs, TrainConfig, build_learner, save_checkpoint

sys.path.insert(0, str(Path(__file__).resolve().parent / 'support'))
from loop import PATIENT, SMALL, launch_argv, read_bag  # noqa: E402

BUDGET = 12


def tiny_model(path: Path) -> Path:
    """An untrained width-16 actor with BEV injection, written by training's own checkpoint writer."""
    config = TrainConfig(network=NetworkConfig(width=16, gcn_layers=1, heads=2), seed=2)
    save_checkpoint(path, build_learner(config, device='cpu'), step=0, config=config, graph_kind='skeleton3d',
                    rngs=Rngs(np.random.default_rng(0), torch.Generator().manual_seed(0)))
    return path


@pytest.mark.slow
def test_the_node_graph_runs_a_short_episode_with_the_learned_policy(tmp_path: Path) -> None:
    bag, model = tmp_path / 'bag', tiny_model(tmp_path / 'model.pt')
    argv = launch_argv('explore.launch.yaml', *SMALL, f'sim_bridge:frame_budget:={BUDGET}',
                       f'episode_recorder:output:={bag}', *PATIENT, 'policy:policy:=learned',
                       f'policy:checkpoint:={model}')
    result = subprocess.run(argv, capture_output=True, text=True, timeout=900, check=False)
    assert result.returncode == 0, result.stdout[-3000:]
    assert f"Policy 'learned' (model '{model}'" in result.stdout
    topics = read_bag(bag)
    requests, graphs, records = topics['/decision_request'], topics['/graph'], topics['/decision_record']
    assert [r.step_id for r in requests] == list(range(1, len(requests) + 1))
    assert [g.step_id for g in graphs] == [r.step_id for r in requests]
    assert len(records) >= 1 and len(topics['/plan']) == len(records)
    for record in records:
        assert record.policy == 'learned' and record.chosen_candidate >= 0
        assert record.candidate_scores[record.chosen_candidate] == max(record.candidate_scores)
    assert topics['/episode_status'][-1].frames_used == BUDGET
