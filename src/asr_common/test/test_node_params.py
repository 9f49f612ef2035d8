"""--help on every executable of the package, and the parameter table behind it."""

from __future__ import annotations

import subprocess

import pytest

from asr_common.node_params import Param, declare, help_text, wants_help

EXECUTABLES = ['episode_recorder', 'demo_publisher', 'asr_launch', 'asr_bag_repair', 'asr_bag_info', 'asr_bag_play',
               'asr_bag_export', 'camera_pose']


def test_wants_help_only_before_ros_args() -> None:
    assert wants_help(['node', '--help'])
    assert wants_help(['node', '-h', '--ros-args', '-p', 'a:=1'])
    assert not wants_help(['node', '--ros-args', '-p', 'help:=--help'])
    assert not wants_help(['node'])


def test_help_text_lists_every_parameter() -> None:
    text = help_text(executable='x', summary='Does x.', params={'alpha': Param(1, 'first'), 'b': Param('s', 'second')})
    assert 'usage: x [--ros-args' in text
    assert "  alpha  first (default: 1)" in text
    assert "  b      second (default: 's')" in text


@pytest.mark.parametrize('executable', EXECUTABLES)
def test_every_executable_has_help(executable: str) -> None:
    result = subprocess.run([executable, '--help'], capture_output=True, text=True, timeout=60, check=False)
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith('usage:')


def test_declared_parameters_carry_their_description() -> None:
    import rclpy  # noqa: PLC0415 - this one test needs a ROS context

    rclpy.init()
    try:
        node = rclpy.create_node('described')
        values = declare(node, {'alpha': Param(1.5, 'what alpha is for')})
        descriptor = node.describe_parameter('alpha')
        assert values == {'alpha': 1.5} and descriptor.description == 'what alpha is for' and descriptor.name == 'alpha'
        node.destroy_node()
    finally:
        rclpy.try_shutdown()
