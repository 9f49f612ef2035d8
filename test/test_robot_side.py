"""A robot's install starts and works without the simulator, the experiments package and open3d.

A robot runs the real Azure Kinect driver, not our simulator, and no experiments: its install is
asr_msgs, asr_common, the three node packages, the robot adapters and the bringup package. Their
package.xml files name none of the three, and every robot-side executable runs here with the three
made unimportable (stand-in packages that raise ImportError come first on PYTHONPATH): its --help, the
robot's launch files, and the four nodes over DDS on a frame and an episode status this test publishes.
(test_robot_loop.py runs the robot launch itself so, against the simulator in the driver's layout.)
"""

from __future__ import annotations

import subprocess
import sys
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import pytest
import rclpy
from asr_msgs.msg import DecisionRequest, EpisodeStatus, TopoGraph

sys.path.insert(0, str(Path(__file__).resolve().parent / 'support'))
from frame_publisher import LATCHED, FramePublisher  # noqa: E402
from processes import NOT_ON_A_ROBOT, ROOT, SUPPORT, robot_environment, start, stop, wait_for_text  # noqa: E402

ROBOT_PACKAGES = ('asr_msgs', 'asr_common', 'asr_mapping', 'asr_skeleton', 'asr_policy', 'asr_robot', 'asr_bringup')
ROBOT_EXECUTABLES = ['mapping', 'skeleton', 'policy', 'episode_recorder', 'asr_launch', 'asr_bag_info',
                     'asr_bag_repair', 'asr_bag_play', 'asr_bag_export', 'asr_map_refine', 'asr_dataset', 'asr_train',
                     'camera_pose', 'nav_monitor']


def dependencies(package: str) -> set[str]:
    """Every package ``package.xml`` names as a build, exec or plain dependency (not a test one)."""
    tree = ElementTree.parse(ROOT / 'src' / package / 'package.xml')
    return {e.text.strip() for tag in ('depend', 'exec_depend', 'build_depend', 'buildtool_depend')
            for e in tree.getroot().iter(tag)}


def test_the_robots_packages_name_neither_the_simulator_the_experiments_nor_open3d() -> None:
    ours = {p.name for p in (ROOT / 'src').iterdir() if (p / 'package.xml').is_file()}
    closure, todo = set(), list(ROBOT_PACKAGES)
    while todo:  # the robot's packages and every package of ours they pull in
        package = todo.pop()
        if package not in closure:
            closure.add(package)
            todo += [d for d in dependencies(package) if d in ours]
    assert closure == set(ROBOT_PACKAGES)
    named = {d for package in ROBOT_PACKAGES for d in dependencies(package)}
    assert not named & {'asr_sim_bridge', 'asr_experiments', 'open3d', 'python3-open3d'}


@pytest.mark.parametrize('module', NOT_ON_A_ROBOT)
def test_the_stand_ins_really_block_what_a_robot_lacks(module: str) -> None:
    result = subprocess.run([sys.executable, '-c', f'import {module}'], env=robot_environment(),
                            capture_output=True, text=True, check=False, timeout=120)
    assert result.returncode == 1 and f'{module} is not installed on this robot' in result.stderr


@pytest.mark.parametrize('executable', ROBOT_EXECUTABLES)
def test_each_robot_side_executable_answers_help_without_the_simulator(executable: str) -> None:
    result = subprocess.run([executable, '--help'], env=robot_environment(), capture_output=True, text=True,
                            check=False, timeout=120)
    assert result.returncode == 0, result.stderr[-2000:]
    assert 'usage' in result.stdout.lower() and 'ImportError' not in result.stderr


@pytest.mark.parametrize('launch', [['robot.launch.yaml'], ['replay.launch.yaml', 'bag:=bags/sample_episode']])
def test_the_robots_launch_files_resolve_without_the_simulator(launch: list[str]) -> None:
    result = subprocess.run(['asr_launch', 'asr_bringup', *launch, '--dry-run'], env=robot_environment(),
                            capture_output=True, text=True, check=False, timeout=120, cwd=ROOT)
    assert result.returncode == 0, result.stderr
    assert 'asr_sim_bridge' not in result.stdout and 'asr_experiments' not in result.stdout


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


@pytest.mark.slow
def test_the_robot_side_nodes_map_and_answer_a_decision_without_the_simulator(tmp_path: Path,
                                                                                robot: RobotWatcher) -> None:
    bag = tmp_path / 'robot_bag'
    launch = start(['asr_launch', str(SUPPORT / 'robot_side' / 'robot_nodes.launch.yaml'),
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
