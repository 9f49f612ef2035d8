"""Half of the node set starts late: the others wait for it, nobody crashes, and the episode is the one a launch
of all the nodes at once takes (the headless runner's, which test_closed_loop.py shows is that one).

The halves are two_hosts_robot.launch.yaml (bridge and recorder) and two_hosts_workstation.launch.yaml
(mapping, skeleton, policy); the late one starts only once the early one has said it is up and waiting.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent / 'support'))
from loop import PATIENT, SMALL, command_words, half_argv, positions, read_bag  # noqa: E402
from processes import start, stop, wait_for_text  # noqa: E402

BUDGET = 8
EPISODE = [*SMALL, f'sim_bridge:frame_budget:={BUDGET}']
ROBOT_NODES = ('sim_bridge', 'episode_recorder')
WORKSTATION_NODES = ('mapping', 'skeleton', 'policy')


@pytest.mark.faults
@pytest.mark.slow
@pytest.mark.parametrize('late', ['workstation', 'robot'])
def test_when_one_half_starts_late_the_other_waits_and_the_episode_is_the_same(late: str, tmp_path: Path) -> None:
    bag = tmp_path / 'episode'
    overrides = [*EPISODE, *PATIENT, f'episode_recorder:output:={bag}']
    robot_argv = half_argv('two_hosts_robot.launch.yaml', overrides, nodes=ROBOT_NODES)
    workstation_argv = half_argv('two_hosts_workstation.launch.yaml', overrides, nodes=WORKSTATION_NODES)
    if late == 'workstation':
        robot = start(robot_argv, log=tmp_path / 'robot.log')
        wait_for_text(robot, 'Recording', timeout=120)
        wait_for_text(robot, "Scene 'two_room'", timeout=120)  # up, and holding its first frame for the mapper
        workstation = start(workstation_argv, log=tmp_path / 'workstation.log')
    else:
        workstation = start(workstation_argv, log=tmp_path / 'workstation.log')
        wait_for_text(workstation, 'waits for the bridge', timeout=120)
        wait_for_text(workstation, 'Skeleton graphs', timeout=120)
        robot = start(robot_argv, log=tmp_path / 'robot.log')
    try:
        assert workstation.process.wait(timeout=1200) == 0, workstation.output()[-3000:]
    finally:
        assert stop(robot, timeout=60) == 0, robot.output()[-3000:]
        stop(workstation)
    assert 'Traceback' not in workstation.output() + robot.output()
    topics = read_bag(bag)
    assert len(topics['/camera_pose']) == BUDGET
    headless = tmp_path / 'headless'
    alone = subprocess.run(['asr_headless', *command_words(*EPISODE), '--output', str(headless)],
                           capture_output=True, text=True, timeout=1200, check=False)
    assert alone.returncode == 0, alone.stderr[-3000:]
    assert np.allclose(positions(topics), positions(read_bag(headless)), atol=1e-9)
