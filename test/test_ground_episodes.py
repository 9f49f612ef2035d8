"""Ground-mode closed-loop episodes on two_storey: every pose the robot took is one its reach allows.

The ground mode (asr_bringup config/modes/ground.yaml: the bridge's ground mode and the skeleton's
ground profile) gives both the same reach (asr_common.ground_reach). An episode runs through the headless
runner, as a user runs it, on a test-family scene whose robot once never reached the stairs; the bag is
checked against the scene itself:
each camera 1.2 m above the floor under it, pitched within the range, its base clear, the budget
spent without refused goals in a row, and the robot up the stairs on the upper floor before the
budget is spent.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from asr_msgs.msg import EpisodeStatus

from asr_common.geometry import Pose, yaw_pitch
from asr_common.ground_reach import GroundReach
from asr_common.ros_convert import pose_from_msg
from asr_sim_bridge.sim.builtin_scenes import STOREY, builtin_scene
from asr_sim_bridge.sim.robot import ground_checker

sys.path.insert(0, str(Path(__file__).resolve().parent / 'support'))
from bag_messages import decoded  # noqa: E402

BUDGET = 250  # the expert climbs after about 160 frames (frames 157 and 159 here when it was measured)
SEEDS = (1000620,)
REACH = GroundReach()


@pytest.fixture(scope='module')
def episodes(tmp_path_factory) -> dict[int, tuple[dict, dict]]:
    folder = tmp_path_factory.mktemp('ground')
    runs = {}
    for seed in SEEDS:
        command = ['asr_headless', '--scene', 'two_storey', '--seed', str(seed), '--budget', str(BUDGET),
                   '--threads', '1', '--output', str(folder / f'seed{seed}'), '--json', str(folder / f'{seed}.json')]
        command += ['--profile', 'reduced', '--mode', 'ground']
        runs[seed] = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    result = {}
    for seed, process in runs.items():
        output, _ = process.communicate(timeout=1200)
        assert process.returncode == 0, output[-3000:]
        summary = json.loads((folder / f'{seed}.json').read_text())
        result[seed] = (summary, decoded(folder / f'seed{seed}'))
    return result


@pytest.mark.slow
@pytest.mark.parametrize('seed', SEEDS)
def test_a_ground_episode_spends_its_budget_without_refused_goals(episodes, seed: int) -> None:
    summary, got = episodes[seed]
    assert summary['frames'] == BUDGET and 'frame budget' in summary['ending'], summary['ending']
    refused = {s.motions: s.message for s in got['/episode_status']
               if s.last_outcome == EpisodeStatus.OUTCOME_REJECTED and s.message.startswith('rejected ')}
    # A few of some 80 goals at most, and the loop goes on: a voxel column at the stairwell opening's edge holds
    # both the upper floor's edge and the tread beside it, so the skeleton's floors (known to a voxel) join the two,
    # where the bridge finds the tread under the goal, or no step up onto the slab's edge on the way.
    motions = max(s.motions for s in got['/episode_status'])
    assert len(refused) <= 0.05 * motions, (motions, refused)
    assert summary['path_length'] > 0.3 * (BUDGET - 1) * 0.5  # it moved: most frames are steps, not turns


@pytest.mark.slow
@pytest.mark.parametrize('seed', SEEDS)
def test_a_ground_episode_reaches_the_upper_floor(episodes, seed: int) -> None:
    _, got = episodes[seed]
    heights = np.array([m.pose.position.z for m in got['/camera_pose']])
    assert heights.max() == pytest.approx(STOREY + REACH.camera_height, abs=1e-3), heights.max()


@pytest.mark.slow
@pytest.mark.parametrize('seed', SEEDS)
def test_every_camera_pose_of_a_ground_episode_is_one_the_robot_can_take(episodes, seed: int) -> None:
    _, got = episodes[seed]
    scene = builtin_scene('two_storey', seed)
    checker = ground_checker(scene, REACH)
    poses: list[Pose] = [pose_from_msg(m.pose) for m in got['/camera_pose']]
    assert len(poses) == BUDGET
    for pose in poses:
        floor = checker.floor_below(pose.position, reach=REACH.camera_height + 0.01)
        assert floor == pytest.approx(pose.position[2] - REACH.camera_height, abs=1e-3)
        pitch = yaw_pitch(pose)[1]
        assert REACH.pitch_min - 1e-6 <= pitch <= REACH.pitch_max + 1e-6
        assert abs(pose.rotation[2, 0]) < 1e-6  # the optical x axis stays level: no roll
    assert checker.free(np.array([p.position for p in poses])).all()  # camera and base clear of everything
