"""Many episodes in one launch: after the first episode the bridge's reset_episode starts a second, mapping,
skeleton and policy start afresh on its id, and it is the episode a fresh launch takes.

The fresh launch is the headless runner's episode, which test_closed_loop.py shows is the node
graph's. The second episode runs on another scene seed than the first, so a map, trajectory or
step count left over from the first would show in its path.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import rclpy
from asr_msgs.srv import ResetEpisode

from asr_common.ros_convert import stamp_ns

sys.path.insert(0, str(Path(__file__).resolve().parent / 'support'))
from loop import PATIENT, SMALL, positions, read_bag  # noqa: E402
from processes import start, stop, wait_for_text  # noqa: E402
from ros_watch import Watcher  # noqa: E402

BUDGET = 10
EPISODE = [*SMALL, f'sim_bridge:frame_budget:={BUDGET}']
SECOND_SEED = 3


@pytest.fixture
def watcher():
    rclpy.init()
    watch = Watcher('reset_caller')
    yield watch
    watch.node.destroy_node()
    rclpy.try_shutdown()


def second_episode(topics: dict[str, list], episode: str) -> tuple[np.ndarray, list]:
    """The camera positions and decision records of ``episode`` in a bag of several, by its first status's stamp."""
    first = min(stamp_ns(s.header) for s in topics['/episode_status'] if s.episode_id == episode)
    poses = [m for m in topics['/camera_pose'] if stamp_ns(m.header) >= first]
    records = [r for r in topics['/decision_record'] if r.episode_id == episode]
    return positions({'/camera_pose': poses}), records


@pytest.mark.slow
def test_a_second_episode_in_the_same_launch_is_the_episode_a_fresh_launch_takes(watcher: Watcher,
                                                                                 tmp_path: Path) -> None:
    bag, maps = tmp_path / 'episodes', tmp_path / 'maps'
    overrides = [*EPISODE, *PATIENT, f'episode_recorder:output:={bag}', f'policy:map_directory:={maps}',
                 'sim_bridge:episode_id:=first', 'policy:exit_when_done:=false']
    launch = start(['asr_launch', 'asr_sim_bridge', 'explore.yaml', *[w for o in overrides for w in ('--param', o)]],
                   log=tmp_path / 'launch.log')
    try:
        wait_for_text(launch, 'Map saved', timeout=1200)
        client = watcher.node.create_client(ResetEpisode, 'reset_episode')
        answer = watcher.call(client, ResetEpisode.Request(episode_id='second', scene='two_room', seed=SECOND_SEED))
        assert answer.success, answer.message
        wait_for_text(launch, 'Map saved', timeout=1200, times=2)
    finally:
        assert stop(launch, timeout=120) == 0, launch.output()[-3000:]
    assert 'Traceback' not in launch.output()
    assert (maps / 'first' / 'map.ply').is_file() and (maps / 'second' / 'map.ply').is_file()
    topics = read_bag(bag)
    updates = [u for u in topics['/map_updated'] if u.episode_id == 'second']
    assert updates[0].frames_integrated == 1 and updates[-1].frames_integrated == BUDGET  # a fresh map
    nodes, records = second_episode(topics, 'second')
    assert [r.step_id for r in records] == list(range(1, len(records) + 1))  # step ids from 1 again
    headless = tmp_path / 'headless'
    alone = subprocess.run(['asr_headless', *[w for o in EPISODE for w in ('--param', o)], '--seed', str(SECOND_SEED),
                            '--output', str(headless)], capture_output=True, text=True, timeout=1200, check=False)
    assert alone.returncode == 0, alone.stderr[-3000:]
    fresh = positions(read_bag(headless))
    assert len(nodes) == len(fresh) == BUDGET
    assert np.allclose(nodes, fresh, atol=1e-9)
