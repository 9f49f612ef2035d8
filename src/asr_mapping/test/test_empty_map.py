"""Every path that handles "nothing yet": an empty map saves, publishes and scores without crashing."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from asr_common import names
from asr_common.geometry import Intrinsics, camera_pose
from asr_common.rgbd_frames import Frame
from asr_mapping import map_messages
from asr_mapping.mapper import Mapper, MapperConfig
from asr_mapping.ply import FIELDS, read_ply
from asr_mapping.scoring import ScoringConfig

INTRINSICS = Intrinsics(width=64, height=64, fx=32.0, fy=32.0, cx=31.5, cy=31.5)


def test_an_empty_map_saves_a_valid_empty_3dgs_ply(tmp_path: Path) -> None:
    ply, grid = Mapper(MapperConfig(device='cpu')).save(tmp_path / 'map')
    header = ply.read_bytes().split(b'end_header\n')[0].decode()
    assert 'element vertex 0' in header and all(f'property float {name}' in header for name in FIELDS)
    assert len(read_ply(ply).means) == 0
    assert np.load(grid)['log_odds'].size == 0


def test_an_empty_map_gives_empty_clouds_and_a_zero_count_update() -> None:
    mapper = Mapper(MapperConfig(device='cpu'))
    maps = mapper.clouds()
    clouds, updated = map_messages.map_messages(maps, header=map_messages.map_header(None, 'map'), frames=0, dropped=0,
                                                seconds=0.0, with_gaussians=True)
    assert set(clouds) == set(names.CLOUDS)
    assert all(c.width == 0 and len(c.data) == 0 for c in clouds.values())
    assert updated.frames_integrated == updated.num_gaussians == updated.num_rois == 0


def test_scoring_refuses_a_map_without_frames_and_answers_zero_candidates() -> None:
    mapper = Mapper(MapperConfig(device='cpu', scoring=ScoringConfig(width=8, height=8)))
    with pytest.raises(ValueError, match='no frame'):
        mapper.score([camera_pose(np.zeros(3), yaw=0.0)])
    depth = np.full((64, 64), 2.0, np.float32)
    mapper.integrate(Frame(1, np.full((64, 64, 3), 128, np.uint8), depth, INTRINSICS, np.eye(3), np.zeros(3)))
    mapper.clouds()
    scores = mapper.score([])
    answer = map_messages.fill_scores(map_messages.ScoreViewpoints.Response(), scores, pixels=64, seconds=0.0)
    assert answer.success and list(answer.roi_offsets) == [0] and len(answer.visible_frontiers) == 0
