"""The start-up race of issue 11 over real DDS: a frame's parts in any arrival order are integrated; an empty map saves.

The parts of a frame are published one per tick of a 30 ms timer, so every order of
colour, depth, camera info and pose reaches the node in that order, tens of milliseconds
apart. The old node dropped a frame whose camera info came after its pose.
"""

from __future__ import annotations

import itertools
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import rclpy
from asr_msgs.msg import MapUpdated
from asr_msgs.srv import SaveMap
from geometry_msgs.msg import PoseStamped
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CameraInfo, Image

sys.path.insert(0, str(Path(__file__).resolve().parent / 'support'))
from processes import start, stop, wait_for_text  # noqa: E402
from ros_watch import Watcher  # noqa: E402

LATCHED = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
ORDERS = list(itertools.permutations(('colour', 'depth', 'info', 'pose')))
SIZE = 16


class FramePublisher(Watcher):
    """Publishes the parts of a frame in a given order, one per timer tick."""

    def __init__(self) -> None:
        super().__init__('race_test')
        self.updates: list[MapUpdated] = []
        self.node.create_subscription(MapUpdated, 'map_updated', self.updates.append, LATCHED)
        self.publishers = {'colour': self.node.create_publisher(Image, 'rgb/image_raw', LATCHED),
                           'depth': self.node.create_publisher(Image, 'depth_to_rgb/image_raw', LATCHED),
                           'info': self.node.create_publisher(CameraInfo, 'rgb/camera_info', LATCHED),
                           'pose': self.node.create_publisher(PoseStamped, 'camera_pose', LATCHED)}
        self._queue: list[tuple[str, object]] = []
        self.node.create_timer(0.03, self._publish_next)

    def _publish_next(self) -> None:
        if self._queue:
            part, msg = self._queue.pop(0)
            self.publishers[part].publish(msg)

    def wait_for_mapping(self) -> None:
        self.spin_until(lambda: min(p.get_subscription_count() for p in self.publishers.values()) > 0, timeout=60)

    def send(self, sec: int, order: tuple[str, ...]) -> None:
        messages = frame_parts(sec)
        self._queue = [(part, messages[part]) for part in order]
        self.spin_until(lambda: not self._queue, timeout=30)

    def frames(self) -> int:
        return self.updates[-1].frames_integrated if self.updates else 0


def frame_parts(sec: int) -> dict:
    """A 16x16 frame 2 m in front of a wall, all four parts stamped ``sec``."""
    info = CameraInfo(width=SIZE, height=SIZE, k=[10.0, 0.0, 7.5, 0.0, 10.0, 7.5, 0.0, 0.0, 1.0])
    colour = Image(encoding='rgb8', width=SIZE, height=SIZE, step=SIZE * 3,
                   data=np.random.default_rng(sec).integers(0, 255, SIZE * SIZE * 3, dtype=np.uint8).tobytes())
    depth = Image(encoding='16UC1', width=SIZE, height=SIZE, step=SIZE * 2,
                  data=np.full(SIZE * SIZE, 2000, '<u2').tobytes())
    pose = PoseStamped()
    pose.pose.orientation.w = 1.0
    pose.pose.position.x = 0.01 * sec
    for msg in (info, colour, depth, pose):
        msg.header.stamp.sec = sec
    return {'colour': colour, 'depth': depth, 'info': info, 'pose': pose}


@pytest.fixture
def ros():
    rclpy.init()
    publisher = FramePublisher()
    yield publisher
    publisher.node.destroy_node()
    rclpy.try_shutdown()


def test_a_frame_is_integrated_whatever_order_its_parts_arrive_in(tmp_path: Path, ros: FramePublisher) -> None:
    mapping = start(['mapping', '--ros-args', '-p', 'iterations:=1', '-p', 'train_width:=16', '-p', 'train_height:=16'],
                    log=tmp_path / 'mapping.log')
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
    mapping = start(['mapping', '--ros-args', '-p', 'iterations:=1', '-p', 'train_width:=16', '-p', 'train_height:=16',
                     '-p', 'sync_timeout:=0.5'], log=tmp_path / 'mapping.log')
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


def test_saving_an_empty_map_writes_a_valid_ply_and_the_node_keeps_mapping(tmp_path: Path, ros: FramePublisher) -> None:
    mapping = start(['mapping', '--ros-args', '-p', 'iterations:=1', '-p', 'train_width:=16', '-p', 'train_height:=16'],
                    log=tmp_path / 'mapping.log')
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
