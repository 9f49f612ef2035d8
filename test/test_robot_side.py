"""The robot-side executables start and work without the simulator and without open3d.

A robot runs the real Azure Kinect driver, not our simulator: mapping, skeleton, policy,
the recorder, the launcher and the bag tools must not need asr_sim_bridge or open3d.
Each runs here with both made unimportable (stand-in packages that raise ImportError
come first on PYTHONPATH): its --help, and the four nodes over DDS on a frame and an
episode status this test publishes.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
import rclpy
from asr_msgs.msg import DecisionRequest, EpisodeStatus, TopoGraph

sys.path.insert(0, str(Path(__file__).resolve().parent / 'support'))
from frame_publisher import LATCHED, FramePublisher  # noqa: E402
from processes import SUPPORT, start, stop, wait_for_text  # noqa: E402

BLOCKED = SUPPORT / 'robot_side' / 'blocked'
ROBOT_EXECUTABLES = ['mapping', 'skeleton', 'policy', 'episode_recorder', 'asr_launch', 'asr_bag_info',
                     'asr_bag_repair', 'asr_bag_play', 'asr_bag_export', 'camera_pose', 'nav_monitor']


def robot_environment() -> dict[str, str]:
    """This environment with asr_sim_bridge and open3d unimportable."""
    return {**os.environ, 'PYTHONPATH': f"{BLOCKED}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}


def test_the_stand_ins_really_block_the_simulator_and_open3d() -> None:
    for module in ('asr_sim_bridge', 'open3d'):
        result = subprocess.run([sys.executable, '-c', f'import {module}'], env=robot_environment(),
                                capture_output=True, text=True, check=False, timeout=120)
        assert result.returncode == 1 and f'{module} is not installed on this robot' in result.stderr


@pytest.mark.parametrize('executable', ROBOT_EXECUTABLES)
def test_each_robot_side_executable_answers_help_without_the_simulator(executable: str) -> None:
    result = subprocess.run([executable, '--help'], env=robot_environment(), capture_output=True, text=True,
                            check=False, timeout=120)
    assert result.returncode == 0, result.stderr[-2000:]
    assert 'usage' in result.stdout.lower() and 'ImportError' not in result.stderr


class RobotWatcher(FramePublisher):
    """Publishes a frame and an episode status; watches requests, map updates and graphs."""

    def __init__(self) -> None:
        super().__init__()
        self.requests: list[DecisionRequest] = []
        self.graphs: list[TopoGraph] = []
        self.node.create_subscription(DecisionRequest, 'decision_request', self.requests.append, LATCHED)
        self.node.create_subscription(TopoGraph, 'graph', self.graphs.append, LATCHED)
        self.status = self.node.create_publisher(EpisodeStatus, 'episode_status', LATCHED)


@pytest.fixture
def robot():
    rclpy.init()
    watcher = RobotWatcher()
    yield watcher
    watcher.node.destroy_node()
    rclpy.try_shutdown()


def test_the_robot_side_nodes_map_and_answer_a_decision_without_the_simulator(tmp_path: Path,
                                                                                robot: RobotWatcher) -> None:
    bag = tmp_path / 'robot_bag'
    launch = start(['asr_launch', str(SUPPORT / 'robot_side' / 'robot_nodes.yaml'),
                    '--param', f'episode_recorder:output:={bag}'], log=tmp_path / 'launch.log', env=robot_environment())
    try:
        wait_for_text(launch, 'waits for the bridge', timeout=120)
        robot.wait_for_mapping()
        robot.send(10, ('colour', 'depth', 'info', 'pose'))
        robot.spin_until(lambda: robot.frames() == 1, timeout=120)
        robot.status.publish(EpisodeStatus(episode_id='robot', frames_used=1, frame_budget=10,
                                           motion=EpisodeStatus.MOTION_IDLE))
        robot.spin_until(lambda: robot.graphs, timeout=300)
        assert robot.requests[0].frames_required == 1 and robot.graphs[0].step_id == robot.requests[0].step_id
        assert 'ImportError' not in launch.output() and 'Traceback' not in launch.output()
    finally:
        assert stop(launch, timeout=120) == 0, launch.output()[-3000:]
    assert (bag / 'metadata.yaml').exists()
