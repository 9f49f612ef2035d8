"""A node's parameters read without the node: defaults, files' /** and own sections, launch values, overrides."""

from __future__ import annotations

from pathlib import Path

import pytest

from asr_common.errors import ConfigError
from asr_common.launch_description import ParamValue
from asr_common.node_config import node_parameters, split_override
from asr_common.node_params import Param

PARAMS = {'scene': Param('apartment', ''), 'budget': Param(200, ''), 'rate': Param(1.0, ''), 'points': Param(True, '')}


def test_files_then_overrides_win_in_order(tmp_path: Path) -> None:
    config = tmp_path / 'p.yaml'
    config.write_text('/**:\n  ros__parameters:\n    scene: two_room\n    other: 1\n'
                      'bridge:\n  ros__parameters:\n    budget: 40\n    rate: 2\n')
    values = node_parameters('bridge', PARAMS, sources=[config], overrides=['bridge:budget:=60', 'policy:seed:=3'])
    assert values == {'scene': 'two_room', 'budget': 60, 'rate': 2.0, 'points': True}


def test_a_nodes_own_entries_beat_wildcard_ones_whatever_their_order_as_rclpy_merges_them(tmp_path: Path) -> None:
    own, wildcard = tmp_path / 'own.yaml', tmp_path / 'wildcard.yaml'
    own.write_text('bridge:\n  ros__parameters:\n    budget: 40\n')
    wildcard.write_text('/**:\n  ros__parameters:\n    budget: 90\n    scene: two_room\n')
    values = node_parameters('bridge', PARAMS, sources=[own, wildcard, ParamValue('rate', '2.5')])
    assert values == {'scene': 'two_room', 'budget': 40, 'rate': 2.5, 'points': True}  # '2.5' read as YAML, as -p


def test_bad_overrides_and_types_are_refused_with_the_name(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="no parameter 'speed'"):
        node_parameters('bridge', PARAMS, overrides=['bridge:speed:=1'])
    with pytest.raises(ConfigError, match="'budget' must be int"):
        node_parameters('bridge', PARAMS, overrides=['bridge:budget:=many'])
    with pytest.raises(ConfigError, match="'points' must be bool"):
        node_parameters('bridge', PARAMS, overrides=['bridge:points:=1'])
    with pytest.raises(ConfigError, match='NODE:NAME:=VALUE'):
        split_override('budget=3')
    with pytest.raises(ConfigError, match='Cannot read parameter file'):
        node_parameters('bridge', PARAMS, sources=[tmp_path / 'missing.yaml'])
