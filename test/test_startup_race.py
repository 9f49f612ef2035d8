"""The start-up race over real DDS: a frame's parts in any arrival order are integrated; an empty map saves.

The parts of a frame are published one per tick of a 30 ms timer, so every order of
colour, depth, camera info and pose reaches the node in that order, tens of milliseconds
apart: a frame whose camera info comes after its pose must wait for it, not be dropped.
"""

from __future__ import annotations

import itertools
import subprocess
import sys
from pathlib import Path

import pytest
import rclpy
from asr_msgs.srv import SaveMap

sys.path.insert(0, str(Path(__file__).resolve().parent / 'support'))
from frame_publisher import FramePublisher  # noqa: E402
from processes import start, stop, wait_for_text  # noqa: E402

ORDERS = list(itertools.permutations(('colour', 'depth', 'info', 'pose')))

# the test's publisher latches, as the simulator does
MAPPING = ['mapping', '--ros-args', '-p', 'sensor_qos:=latched', '-p', 'iterations:=1', '-p', 'train_width:=16',
           '-p', 'train_height:=16']


@pytest.fixture
def ros():
    rclpy.init()
    publisher = FramePublisher()
    yield publisher
    publisher.node.destroy_node()
    rclpy.try_shutdown()


@pytest.mark.slow
def test_a_frame_is_integrated_whatever_order_its_parts_arrive_in(tmp_path: Path, ros: FramePublisher) -> None:
    mapping = start(MAPPING, log=tmp_path / 'mapping.log')
    try:
        wait_for_text(mapping, 'Mapping at', timeout=60)
        ros.wait_for_mapping()
        for number, order in enumerate(ORDERS, start=1):
            ros.send(10 + number, order)
            ros.spin_until(lambda n=number: ros.frames() == n, timeout=60)
        assert ros.updates[-1].frames_dropped == 0, mapping.output()
        assert 'Dropped' not in mapping.output()
    finally:
        assert stop(mapping) == 0, mapping.output()


def test_a_frame_missing_its_camera_info_is_dropped_after_the_sync_timeout_and_the_next_one_is_kept(
        tmp_path: Path, ros: FramePublisher) -> None:
    mapping = start([*MAPPING, '-p', 'sync_timeout:=0.5'], log=tmp_path / 'mapping.log')
    try:
        wait_for_text(mapping, 'Mapping at', timeout=60)
        ros.wait_for_mapping()
        ros.send(10, ('colour', 'depth', 'pose'))  # its camera info never comes
        wait_for_text(mapping, 'no camera info has arrived within 0.5 s', timeout=60)
        ros.spin_until(lambda: ros.updates and ros.updates[-1].frames_dropped == 1, timeout=60)
        ros.send(20, ('pose', 'info', 'depth', 'colour'))
        ros.spin_until(lambda: ros.frames() == 1, timeout=60)
        assert mapping.process.poll() is None
    finally:
        assert stop(mapping) == 0, mapping.output()


@pytest.mark.slow
def test_saving_an_empty_map_writes_a_valid_ply_and_the_node_keeps_mapping(tmp_path: Path, ros: FramePublisher) -> None:
    mapping = start(MAPPING, log=tmp_path / 'mapping.log')
    try:
        wait_for_text(mapping, 'Mapping at', timeout=60)
        client = ros.node.create_client(SaveMap, 'save_map')
        saved = ros.call(client, SaveMap.Request(directory=str(tmp_path / 'empty')))
        assert saved.success, saved.message
        metrics = subprocess.run(['asr_map_metrics', str(tmp_path / 'empty' / 'map.ply'), '--scene', 'two_room',
                                  '--views', '2'], capture_output=True, text=True, check=False, timeout=600)
        assert metrics.returncode == 0, metrics.stderr  # an empty map is a map: it scores as a blank one
        ros.wait_for_mapping()
        ros.send(10, ('info', 'pose', 'colour', 'depth'))
        ros.spin_until(lambda: ros.frames() == 1, timeout=60)
        assert ros.call(client, SaveMap.Request(directory=str(tmp_path / 'one'))).success
        assert (tmp_path / 'one' / 'map.ply').stat().st_size > (tmp_path / 'empty' / 'map.ply').stat().st_size
    finally:
        assert stop(mapping) == 0, mapping.output()
