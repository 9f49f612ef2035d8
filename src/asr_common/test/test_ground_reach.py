"""A ground robot's reach from parameters: the values the bridge and the skeleton share, and bad ones refused."""

from __future__ import annotations

import pytest
import yaml

from asr_common.errors import ConfigError
from asr_common.ground_reach import PARAMS, GroundReach, ground_reach
from asr_common.launch_description import package_share
from asr_common.node_config import node_parameters


def test_the_shared_file_gives_every_node_the_same_reach() -> None:
    shared = package_share('asr_common') / 'config' / 'ground_robot.yaml'
    values = yaml.safe_load(shared.read_text())['/**']['ros__parameters']
    assert set(values) == set(PARAMS)
    for node in ('sim_bridge', 'skeleton'):
        assert ground_reach(node_parameters(node, PARAMS, files=[shared])) == GroundReach(**values)


@pytest.mark.parametrize('bad', [{'pitch_min': 0.3, 'pitch_max': 0.1}, {'camera_height': 0.0}, {'max_climb': -0.1}])
def test_an_impossible_reach_is_refused(bad: dict) -> None:
    values = {name: p.default for name, p in PARAMS.items()} | bad
    with pytest.raises(ConfigError):
        ground_reach(values)
