"""The closed loop over real DDS and in the headless runner: two rooms explored to completion,
the same path both ways."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from asr_msgs.msg import EpisodeStatus

sys.path.insert(0, str(Path(__file__).resolve().parent / 'support'))
from loop import PATIENT, SMALL, command_words, launch_argv, positions, read_bag  # noqa: E402

pytestmark = pytest.mark.slow  # whole episodes: minutes on two cores


def explore(bag: Path, *extra: str, timeout: int = 1500) -> subprocess.CompletedProcess:
    argv = launch_argv('explore.launch.yaml', *SMALL, f'episode_recorder:output:={bag}', *PATIENT, *extra)
    return subprocess.run(argv, capture_output=True, text=True, timeout=timeout, check=False)


def assert_every_decision_recorded(topics: dict[str, list]) -> None:
    requests, graphs, records = topics['/decision_request'], topics['/graph'], topics['/decision_record']
    assert [r.step_id for r in requests] == list(range(1, len(requests) + 1))
    assert [g.step_id for g in graphs] == [r.step_id for r in requests]  # every request answered, in order
    assert len(topics['/plan']) == len(topics['/goal']) == len(records)  # the last request ended the episode
    assert [r.step_id for r in records] == [r.step_id for r in requests[:len(records)]]
    for record in records:
        assert record.chosen_candidate >= 0 and record.policy == 'activegs'
        assert record.reward == -record.travel_cost + record.terminal_bonus and record.travel_cost_weight == 1.0
        assert record.graph_time > 0 and record.scoring_time > 0 and record.decision_time > record.selection_time > 0


def test_the_node_graph_explores_two_rooms_to_completion_and_the_headless_runner_takes_the_same_path(
        tmp_path: Path) -> None:
    nodes_bag, headless_bag = tmp_path / 'nodes', tmp_path / 'headless'
    result = explore(nodes_bag, f'policy:map_directory:={tmp_path / "nodes_map"}')
    assert result.returncode == 0, result.stdout[-3000:]
    assert 'the reconstruction is complete' in result.stdout
    nodes = read_bag(nodes_bag)
    assert_every_decision_recorded(nodes)
    records = nodes['/decision_record']
    assert records[-1].terminal and records[-1].terminal_bonus == 100.0 and not any(r.terminal for r in records[:-1])
    status = nodes['/episode_status'][-1]
    assert status.frames_used < status.frame_budget == 200 and status.last_outcome != EpisodeStatus.OUTCOME_NONE
    assert (tmp_path / 'nodes_map' / 'map.ply').stat().st_size > 0

    summary = tmp_path / 'headless.json'
    headless = subprocess.run(['asr_headless', *command_words(*SMALL), '--output', str(headless_bag),
                               '--json', str(summary)], capture_output=True, text=True, timeout=1500, check=False)
    assert headless.returncode == 0, headless.stderr[-3000:]
    alone = read_bag(headless_bag)
    assert set(alone) == set(nodes)  # the same bag layout
    assert_every_decision_recorded(alone)
    # The deterministic setting (a fixed number of optimisation steps per frame) gives the same episode.
    assert np.allclose(positions(alone), positions(nodes), atol=1e-9)
    assert [r.chosen_candidate for r in alone['/decision_record']] == [r.chosen_candidate for r in records]
    assert json.loads(summary.read_text())['complete'] is True
