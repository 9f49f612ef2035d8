"""asr_select runs each checkpoint as the policy on validation episodes and ships the step its rule picks."""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from asr_experiments.evaluation import read_episodes
from asr_experiments.selection import choose
from asr_policy.learned.model_file import read_checkpoint
from asr_policy.learned.network import NetworkConfig
from asr_policy.learned.training import Rngs, TrainConfig, build_learner, save_checkpoint

sys.path.insert(0, str(Path(__file__).resolve().parent / 'support'))
from loop import TINY, run  # noqa: E402

SELECT = ['--scene', 'two_room', '--scenes', '2', '--seeds', '1', '--budget', '6', '--views', '2', *TINY]


def training_folder(folder: Path) -> Path:
    """Two untrained width-16 actors of different seeds as the checkpoints of steps 100 and 200."""
    folder.mkdir()
    for step, seed in ((100, 2), (200, 3)):
        config = TrainConfig(network=NetworkConfig(width=16, gcn_layers=1, heads=2), seed=seed)
        save_checkpoint(folder / f'checkpoint_{step}.pt', build_learner(config, device='cpu'), step=step,
                        config=config, graph_kind='skeleton3d',
                        rngs=Rngs(np.random.default_rng(0), torch.Generator().manual_seed(0)),
                        sources=('two_room:0', 'two_room:1'))
    return folder


@pytest.mark.slow
def test_the_shipped_step_is_the_rules_choice_on_the_steps_episodes(tmp_path: Path) -> None:
    training, output = training_folder(tmp_path / 'train'), tmp_path / 'select'
    result = run('asr_select', str(training), *SELECT, '--output', str(output), timeout=900)
    assert result.returncode == 0, result.stderr[-3000:]
    rows = {step: read_episodes(output / f'step_{step}' / 'episodes.csv') for step in (100, 200)}
    assert all(len(r) == 2 and {row.scene_seed for row in r} == {1000000, 1000001} for r in rows.values())
    expected = choose(rows)
    state, shipped = read_checkpoint(output / 'policy.pt')
    assert not shipped.resumable and shipped.step == expected.step
    assert shipped.sources == ('two_room:0', 'two_room:1')
    assert shipped.selection['step'] == expected.step and shipped.selection['why'] == expected.why
    assert [r['step'] for r in shipped.selection['results']] == [100, 200]
    chosen, _ = read_checkpoint(training / f'checkpoint_{expected.step}.pt')
    assert all(torch.equal(state['actor'][k], chosen['actor'][k]) for k in chosen['actor'])
    with (output / 'selection.csv').open(newline='') as handle:
        table = list(csv.DictReader(handle))
    assert [(int(line['step']), line['chosen']) for line in table] == [(s, str(s == expected.step)) for s in (100, 200)]
    assert (output / 'selection.png').stat().st_size > 0
    assert f'Chose {expected.why}.' in result.stdout

    again = run('asr_select', str(training), *SELECT, '--output', str(output), timeout=900)
    assert again.returncode == 2 and 'give --resume' in again.stderr  # nothing is run twice or overwritten
    resumed = run('asr_select', str(training), *SELECT, '--resume', '--output', str(output), timeout=900)
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert read_checkpoint(output / 'policy.pt')[1].selection == shipped.selection


def test_a_missing_step_or_folder_is_one_sentence_and_runs_nothing(tmp_path: Path) -> None:
    training, output = training_folder(tmp_path / 'train'), tmp_path / 'select'
    missing = run('asr_select', str(training), '--steps', '300', *SELECT, '--output', str(output))
    assert missing.returncode == 2
    assert missing.stderr.strip() == f"asr_select: '{training}' has no checkpoint_300.pt (it has steps [100, 200])."
    empty = run('asr_select', str(tmp_path / 'none'), *SELECT, '--output', str(output))
    assert empty.returncode == 2 and 'does not exist' in empty.stderr
    assert not output.exists()
