"""The closed loop over real DDS: bridge, mapping, skeleton and policy explore two rooms within a frame budget."""

from __future__ import annotations

import subprocess
from pathlib import Path

from asr_msgs.msg import EpisodeStatus
from rosbags.highlevel import AnyReader


def test_the_node_graph_explores_with_every_decision_recorded(tmp_path: Path) -> None:
    bag = tmp_path / 'episode'
    result = subprocess.run(
        ['asr_launch', 'asr_sim_bridge', 'explore.yaml', '--param', f'episode_recorder:output:={bag}',
         '--param', 'sim_bridge:scene:=two_room', '--param', 'sim_bridge:width:=64', '--param', 'sim_bridge:height:=64',
         '--param', 'sim_bridge:frame_budget:=40', '--param', 'sim_bridge:publish_points:=false',
         '--param', 'mapping:iterations:=1', '--param', 'mapping:scoring_width:=16', '--param', 'mapping:scoring_height:=16',
         '--param', 'skeleton:map_timeout:=600.0'],
        capture_output=True, text=True, timeout=900, check=False)
    assert result.returncode == 0, result.stdout[-3000:]
    topics: dict[str, list] = {}
    with AnyReader([bag]) as reader:
        for connection, _, raw in reader.messages():
            topics.setdefault(connection.topic, []).append(reader.deserialize(raw, connection.msgtype))
    requests, graphs, records = topics['/decision_request'], topics['/graph'], topics['/decision_record']
    assert [r.step_id for r in requests] == list(range(1, len(requests) + 1))
    assert {g.step_id for g in graphs} == {r.step_id for r in requests}  # every request was answered
    assert len(records) >= 1 and all(r.policy == 'activegs' for r in records)
    assert len(topics['/plan']) == len(records) or len(topics['/plan']) == len(records) + 1
    for request, record in zip(requests, records):
        assert record.step_id == request.step_id and record.chosen_candidate >= 0
        assert record.reward == -record.travel_cost + record.terminal_bonus and record.travel_cost_weight == 1.0
    status = topics['/episode_status'][-1]
    assert status.frames_used <= 40 and status.path_length > 0
    ended_complete = records[-1].terminal
    assert ended_complete or status.frames_used >= 40 - 10  # complete, or the budget nearly spent
    assert 'Episode over' in result.stdout
    assert status.last_outcome != EpisodeStatus.OUTCOME_NONE
