"""The camera_pose node under fuzzed base poses over real DDS, from odometry and from a SLAM pose: a pose it
cannot use is dropped with one error line, one it can is published, the node keeps running, and a good pose
afterwards is published.

The poses come from hypothesis (derandomized): each a valid base pose with one part broken,
NaN or infinite coordinates and quaternion components, a zero or tiny quaternion, positions
1e30 and 3e38 m away; or one still usable: a quaternion of any length but zero (it is
normalised), NaN covariances (not read), frame ids of any text (the output is in the map
frame, as the node's map_frame says), stamps from 0 to 2^31 s in any order (passed on).
nav_monitor's fuzz is test_fuzz_nav_monitor.py.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from hypothesis import Phase, given, settings
from hypothesis import strategies as st
from nav_msgs.msg import Odometry

from asr_common.camera_mount import FORWARD_OPTICAL_XYZW, camera_in_map, mount_from
from asr_common.geometry import Pose, rotation_from_quaternion
from asr_common.node_runtime import reliable_latched
from asr_common.ros_convert import pose_msg

sys.path.insert(0, str(Path(__file__).resolve().parent / 'support'))
from fuzz_waits import FuzzCounts, fuzz_counts, lines, print_counts, wait_for  # noqa: E402
from graph_fuzz import BAD_FLOATS, FUZZ, STATUS_STAMPS  # noqa: E402
from node_under_test import node_and_driver  # noqa: E402
from processes import Running  # noqa: E402
from ros_watch import Watcher  # noqa: E402

MOUNT = mount_from(xyz=[0.0, 0.0, 1.2], quaternion_xyzw=FORWARD_OPTICAL_XYZW)  # the node's defaults
DROPPED = {'nan_position': 'its position is not finite', 'bad_orientation': 'not a valid quaternion',
           'zero_quaternion': 'not a valid quaternion', 'tiny_quaternion': 'not a valid quaternion',
           'far_position': 'from the origin'}
TAKEN = ('non_unit_quaternion', 'covariance', 'frame_ids', 'stamp', 'within_reach')
NO_SHRINK = (Phase.explicit, Phase.generate)  # a failure leaves the node's counts behind: shrinking would mislead


class PoseDriver(Watcher):
    """Plays the base's odometry and a SLAM pose; keeps the camera poses the node publishes."""

    def __init__(self) -> None:
        super().__init__('camera_pose_fuzz')
        self.poses: list[PoseStamped] = []
        self.node.create_subscription(PoseStamped, 'camera_pose', self.poses.append, reliable_latched(100))
        self.odom = self.node.create_publisher(Odometry, 'odom', 50)
        self.base_pose = self.node.create_publisher(PoseStamped, 'base_pose', 50)


class CameraPoseNode(NamedTuple):
    """A running camera_pose node, its source (odom or pose), its driver, and the base poses the tests sent it, those
    it dropped and those it published; crashes and hangs."""

    node: Running
    source: str
    driver: PoseDriver
    counts: FuzzCounts


@pytest.fixture(scope='module', params=['odom', 'pose'])
def camera_pose_node(request, tmp_path_factory):
    """A camera_pose node on one source."""
    source = request.param
    argv = ['camera_pose', '--ros-args', '-p', f'source:={source}']
    log = tmp_path_factory.mktemp(f'fuzz_{source}') / 'camera_pose.log'
    with node_and_driver(argv, log=log, ready='Camera pose from', driver=PoseDriver,
                         connected=lambda d: (d.odom if source == 'odom' else d.base_pose).get_subscription_count()
                         ) as (node, driver):
        counts = fuzz_counts('tried', 'dropped', 'published')
        yield CameraPoseNode(node, source, driver, counts)
        print_counts(f'camera_pose from {source}', counts)


def base_pose(data) -> tuple[np.ndarray, np.ndarray]:
    """A valid base pose: a position within 50 m and a unit quaternion (x, y, z, w)."""
    position = np.array(data.draw(st.lists(st.floats(-50, 50), min_size=3, max_size=3)))
    q = np.array(data.draw(st.lists(st.floats(-1, 1), min_size=4, max_size=4)))
    return position, (q / np.linalg.norm(q) if np.linalg.norm(q) > 0.1 else np.array([0.0, 0.0, 0.0, 1.0]))


def break_pose(how: str, position: np.ndarray, q: np.ndarray, data) -> tuple[list[float], list[float]]:
    """The position and quaternion sent for ``how``."""
    position, q = [float(v) for v in position], [float(v) for v in q]
    if how == 'nan_position':
        position[data.draw(st.integers(0, 2))] = data.draw(BAD_FLOATS)
    elif how == 'bad_orientation':
        q[data.draw(st.integers(0, 3))] = data.draw(BAD_FLOATS)
    elif how == 'zero_quaternion':
        q = [0.0, 0.0, 0.0, 0.0]
    elif how == 'tiny_quaternion':
        q = [v * 1e-12 for v in q]
    elif how == 'far_position':
        position[data.draw(st.integers(0, 2))] = data.draw(st.sampled_from([1e30, -1e30, 3e38, -3e38, 1.7e308, 2e6]))
    elif how == 'non_unit_quaternion':
        q = [v * data.draw(st.sampled_from([1e-6, 0.5, 2.0, 1e30, 3e38])) for v in q]
    elif how == 'within_reach':
        position[data.draw(st.integers(0, 2))] = data.draw(st.sampled_from([-1e5, 1e5, 9.9e5]))
    return position, q


def message(source: str, how: str, position: list[float], q: list[float], data):
    """The Odometry or PoseStamped that carries the base pose, its header (and covariance) fuzzed for ``how``."""
    out = Odometry() if source == 'odom' else PoseStamped()
    pose = out.pose.pose if source == 'odom' else out.pose
    p, o = pose.position, pose.orientation
    (p.x, p.y, p.z), (o.x, o.y, o.z, o.w) = position, q
    out.header.frame_id = 'odom' if source == 'odom' else 'map'
    if how == 'frame_ids':
        out.header.frame_id = data.draw(st.one_of(st.sampled_from(['', '/', 'map', 'base_link', 'x' * 5000]),
                                                  st.text(max_size=100)))
        if source == 'odom':
            out.child_frame_id = data.draw(st.text(max_size=100))
    elif how == 'covariance' and source == 'odom':
        out.pose.covariance = [data.draw(st.sampled_from([math.nan, math.inf, -1.0, 0.0])) for _ in range(36)]
        out.twist.twist.linear.x = math.nan
    if data is not None:
        out.header.stamp.sec = data.draw(STATUS_STAMPS['sec'])
        out.header.stamp.nanosec = data.draw(STATUS_STAMPS['nanosec'])
    return out


def expected_camera(position: list[float], q: list[float]):
    """The camera pose the node must publish for a base pose it can use: the normalised base * mount."""
    base = Pose(rotation_from_quaternion(np.array(q)), np.array(position))
    return pose_msg(camera_in_map(base, MOUNT))


def send(camera_pose_node: CameraPoseNode, msg) -> None:
    _, source, driver, counts = camera_pose_node
    (driver.odom if source == 'odom' else driver.base_pose).publish(msg)
    counts['tried'] += 1


@pytest.mark.fuzz
@settings(FUZZ, max_examples=100, phases=NO_SHRINK)
@given(how=st.sampled_from([*DROPPED, *TAKEN]), data=st.data())
def test_a_base_pose_is_dropped_with_its_reason_or_published_normalised(camera_pose_node, how: str, data) -> None:
    node, source, driver, counts = camera_pose_node
    position, q = break_pose(how, *base_pose(data), data)
    msg = message(source, how, position, q, data)
    send(camera_pose_node, msg)
    if how in DROPPED:
        counts['dropped'] += 1
        wait_for(driver, node, counts, lines(node, 'Dropped a base pose', counts['dropped']),
                 f"the error line of dropped pose {counts['dropped']} ({how})")
        assert node.output().count(DROPPED[how]) >= 1
        return
    counts['published'] += 1
    wait_for(driver, node, counts, lambda: len(driver.poses) >= counts['published'],
             f"camera pose {counts['published']} (for a base pose with {how})")
    assert len(driver.poses) == counts['published'], 'a dropped pose was published'
    out, want = driver.poses[-1], expected_camera(position, q)
    assert (out.header.stamp.sec, out.header.stamp.nanosec) == (msg.header.stamp.sec, msg.header.stamp.nanosec)
    assert out.header.frame_id == (msg.header.frame_id or 'map')  # the input's frame (REP-105), map if none
    got = [out.pose.position.x, out.pose.position.y, out.pose.position.z, out.pose.orientation.x,
           out.pose.orientation.y, out.pose.orientation.z, out.pose.orientation.w]
    assert got == pytest.approx([want.position.x, want.position.y, want.position.z, want.orientation.x,
                                 want.orientation.y, want.orientation.z, want.orientation.w], rel=1e-9, abs=1e-9)


@pytest.mark.fuzz
def test_after_the_fuzz_a_good_pose_is_published(camera_pose_node) -> None:
    node, source, driver, counts = camera_pose_node
    if not counts['tried']:
        test_a_base_pose_is_dropped_with_its_reason_or_published_normalised(camera_pose_node)
    assert counts['dropped'] >= 10 and counts['published'] >= 10, counts
    position, q = [1.0, 2.0, 0.0], [0.0, 0.0, 0.0, 1.0]
    send(camera_pose_node, message(source, 'good', position, q, None))
    counts['published'] += 1
    wait_for(driver, node, counts, lambda: len(driver.poses) >= counts['published'], 'the camera pose of a good pose')
    p = driver.poses[-1].pose.position
    assert len(driver.poses) == counts['published'] and (p.x, p.y, p.z) == pytest.approx((1.0, 2.0, 1.2))
    assert node.output().count('Dropped a base pose') == counts['dropped'] and 'Traceback' not in node.output()
