"""replay.launch.yaml: the committed sample episode played into mapping, skeleton and an advisory policy over DDS."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent / 'support'))
from bag_messages import decoded  # noqa: E402
from processes import ROOT  # noqa: E402

SAMPLE = ROOT / 'bags' / 'sample_episode'
SAMPLE_MAP = ROOT / 'bags' / 'sample_episode_map' / 'map.ply'
# The sample's own settings (bags/README.md): the reduced profile, the Gaussians cloud every 10 frames.
SAMPLE_SETTINGS = ['profile:=reduced', '--param', 'mapping:gaussians_every:=10']
# How far the rebuilt map may lie from the recorded one (another CPU's floating point gives another map).
TOLERANCE = {'completeness': 0.03, 'psnr': 1.0, 'depth_mae': 0.05}


def metrics(map_file: Path, tmp_path: Path) -> dict:
    out = tmp_path / f'{map_file.parent.name}.json'
    result = subprocess.run(['asr_map_metrics', str(map_file), '--bag', str(SAMPLE), '--width', '64', '--height', '64',
                             '--views', '10', '--json', str(out)], capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    return json.loads(out.read_text())['metrics']


@pytest.mark.slow
def test_a_replayed_episode_rebuilds_its_map_and_graphs_and_nothing_moves(tmp_path: Path) -> None:
    bag, map_dir = tmp_path / 'replay', tmp_path / 'replay_map'
    launch = subprocess.run(
        ['asr_launch', 'asr_bringup', 'replay.launch.yaml', f'bag:={SAMPLE}', '--param', 'player:rate:=1.0',
         '--param', f'episode_recorder:output:={bag}', '--param', f'policy:map_directory:={map_dir}',
         *SAMPLE_SETTINGS], capture_output=True, text=True, timeout=900)
    assert launch.returncode == 0, launch.stdout[-4000:] + launch.stderr[-4000:]
    recorded, replayed = decoded(SAMPLE), decoded(bag)
    updates = replayed['/map_updated']
    assert updates[-1].frames_integrated == len(recorded['/rgb/image_raw']) and updates[-1].frames_dropped == 0
    assert updates[-1].num_gaussians == pytest.approx(recorded['/map_updated'][-1].num_gaussians, rel=0.05)
    # one graph per request, and the policy advised on each (its plans on advice/, none on plan or goal); it asks
    # whenever the replayed robot has ended a motion and it is not still deciding, so fewer times than recorded
    steps = [r.step_id for r in replayed['/decision_request']]
    assert [g.step_id for g in replayed['/graph']] == steps and 3 <= len(steps) <= len(recorded['/decision_request'])
    assert len(replayed['/advice/plan']) == len(replayed['/advice/goal']) >= len(steps) - 1
    assert '/plan' not in replayed and '/goal' not in replayed
    assert [r.step_id for r in replayed['/decision_record']] == steps[:len(replayed['/decision_record'])]
    before, after = metrics(SAMPLE_MAP, tmp_path), metrics(map_dir / 'map.ply', tmp_path)
    for name, tolerance in TOLERANCE.items():
        assert after[name] == pytest.approx(before[name], abs=tolerance), (name, before, after)
