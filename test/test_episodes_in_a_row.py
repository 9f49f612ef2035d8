"""Five short closed-loop episodes in a row over DDS at the main job's 512x512 frames: none loses a frame at start-up.

A frame whose image comes before its camera info must wait for it: dropped, the episode would
lose its first frame, wait for it and end with an empty map.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent / 'support'))
from loop import launch_argv, read_bag  # noqa: E402

SHORT = ['sim_bridge:scene:=two_room', 'sim_bridge:frame_budget:=8', 'mapping:iterations:=1',
         'mapping:scoring_width:=16', 'mapping:scoring_height:=16']


def ply_vertices(path: Path) -> int:
    header = path.read_bytes().split(b'end_header', 1)[0].decode('ascii')
    return next(int(line.split()[-1]) for line in header.splitlines() if line.startswith('element vertex'))


@pytest.mark.slow
@pytest.mark.parametrize('run', range(5))
def test_a_short_episode_integrates_every_frame_the_bridge_sent(tmp_path: Path, run: int) -> None:
    bag, map_dir = tmp_path / 'bag', tmp_path / 'map'
    argv = launch_argv('explore.launch.yaml', *SHORT, f'episode_recorder:output:={bag}',
                       f'policy:map_directory:={map_dir}')
    result = subprocess.run(argv, capture_output=True, text=True, timeout=900, check=False)
    assert result.returncode == 0, result.stdout[-3000:]
    assert 'Dropped' not in result.stdout, result.stdout[-3000:]
    topics = read_bag(bag)
    sent, updates = len(topics['/rgb/image_raw']), topics['/map_updated']
    assert sent > 1
    assert updates[0].frames_integrated == 1 and updates[0].frames_dropped == 0  # the first frame is in the map
    assert updates[-1].frames_integrated == sent and updates[-1].frames_dropped == 0
    assert ply_vertices(map_dir / 'map.ply') > 0
