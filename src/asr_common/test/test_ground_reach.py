"""A ground robot's reach from parameters: the values the bridge and the skeleton share, and bad ones refused."""

from __future__ import annotations

from pathlib import Path

import pytest

from asr_common.errors import ConfigError
from asr_common.ground_reach import PARAMS, GroundReach, ground_reach
from asr_common.node_config import node_parameters


def test_one_file_gives_every_node_the_same_reach(tmp_path: Path) -> None:
    shared = tmp_path / 'reach.yaml'
    shared.write_text('/**:\n  ros__parameters:\n    camera_height: 0.8\n    pitch_min: 0.0\n    pitch_max: 0.2\n')
    for node in ('sim_bridge', 'skeleton'):
        reach = ground_reach(node_parameters(node, PARAMS, sources=[shared]))
        assert reach == GroundReach(camera_height=0.8, pitch_min=0.0, pitch_max=0.2,
                                    max_climb=PARAMS['max_climb'].default)


@pytest.mark.parametrize('bad', [{'pitch_min': 0.3, 'pitch_max': 0.1}, {'camera_height': 0.0}, {'max_climb': -0.1}])
def test_an_impossible_reach_is_refused(bad: dict) -> None:
    values = {name: p.default for name, p in PARAMS.items()} | bad
    with pytest.raises(ConfigError):
        ground_reach(values)
