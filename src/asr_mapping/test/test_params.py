"""The mapping node's parameter table turns into the core's configuration, and names a bad choice."""

from __future__ import annotations

import pytest

from asr_common.errors import ConfigError
from asr_mapping.params import PARAMS, mapping_config
from asr_mapping.rasterizer import Backend
from asr_mapping.scoring import ExplorationTerm


def defaults() -> dict:
    return {name: p.default for name, p in PARAMS.items()}


def test_the_exploration_term_comes_from_its_parameter() -> None:
    assert mapping_config(defaults()).mapper.scoring.exploration is ExplorationTerm.RAYS
    config = mapping_config({**defaults(), 'exploration_term': 'volume'})
    assert config.mapper.scoring.exploration is ExplorationTerm.VOLUME


def test_an_unknown_exploration_term_is_one_sentence_naming_the_choices() -> None:
    with pytest.raises(ConfigError, match=r"exploration_term 'voxels' is none of 'rays', 'volume'\."):
        mapping_config({**defaults(), 'exploration_term': 'voxels'})


def test_the_rasterizer_backend_comes_from_its_parameter_and_a_bad_one_names_the_choices() -> None:
    assert mapping_config(defaults()).mapper.surfels.backend is Backend.AUTO
    config = mapping_config({**defaults(), 'rasterizer': 'reference'})
    assert config.mapper.surfels.backend is config.mapper.scoring.backend is Backend.REFERENCE
    with pytest.raises(ConfigError, match=r"rasterizer 'cuda' is none of 'auto', 'native', 'reference'\."):
        mapping_config({**defaults(), 'rasterizer': 'cuda'})
