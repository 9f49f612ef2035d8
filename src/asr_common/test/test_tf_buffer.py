"""The transform buffer: chains of static and dynamic edges, interpolated in time, with tf2's errors."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from asr_common.geometry import body_rotation
from asr_common.tf_buffer import (
    LATEST,
    ConnectivityError,
    ExtrapolationError,
    Transform,
    TransformBuffer,
)

S = 10**9  # nanoseconds per second


def yawed(yaw: float, xyz) -> Transform:
    return Transform(body_rotation(yaw), np.asarray(xyz, dtype=float))


def robot(*, cache_ns: int = 10 * S) -> TransformBuffer:
    """REP-105's chain: map -> odom (dynamic), odom -> base_link (dynamic), base_link -> camera (static)."""
    buffer = TransformBuffer(cache_ns=cache_ns)
    buffer.set_transform(parent='base_link', child='camera', stamp=0, transform=yawed(0.0, [0.2, 0.0, 1.0]),
                         static=True)
    for second in range(5):
        buffer.set_transform(parent='odom', child='base_link', stamp=second * S,
                             transform=yawed(0.1 * second, [second, 0.0, 0.0]), static=False)
        buffer.set_transform(parent='map', child='odom', stamp=second * S,
                             transform=yawed(0.0, [0.0, 0.01 * second, 0.0]), static=False)
    return buffer


def test_a_chain_composes_its_edges_at_a_sample_time() -> None:
    got = robot().lookup(target='map', source='camera', stamp=2 * S)
    base = yawed(0.2, [2.0, 0.02, 0.0]).then(yawed(0.0, [0.2, 0.0, 1.0]))
    np.testing.assert_allclose(got.rotation, base.rotation, atol=1e-12)
    np.testing.assert_allclose(got.translation, base.translation, atol=1e-12)


def test_between_samples_translation_is_linear_and_rotation_is_slerped() -> None:
    got = robot().lookup(target='odom', source='base_link', stamp=int(2.25 * S))
    np.testing.assert_allclose(got.translation, [2.25, 0.0, 0.0], atol=1e-12)
    angle = Rotation.from_matrix(got.rotation).as_euler('xyz')
    np.testing.assert_allclose(angle, [0.0, 0.0, 0.225], atol=1e-12)


def test_the_inverse_lookup_is_the_inverse_transform() -> None:
    buffer = robot()
    there = buffer.lookup(target='map', source='camera', stamp=int(3.5 * S))
    back = buffer.lookup(target='camera', source='map', stamp=int(3.5 * S))
    both = there.then(back)
    np.testing.assert_allclose(both.rotation, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(both.translation, np.zeros(3), atol=1e-12)


def test_frames_in_sibling_branches_meet_at_their_common_ancestor() -> None:
    buffer = robot()
    buffer.set_transform(parent='base_link', child='laser', stamp=0, transform=yawed(np.pi, [-0.1, 0.0, 0.3]),
                         static=True)
    got = buffer.lookup(target='laser', source='camera', stamp=S)  # map and odom are not on this chain
    expected = yawed(np.pi, [-0.1, 0.0, 0.3]).inverse().then(yawed(0.0, [0.2, 0.0, 1.0]))
    np.testing.assert_allclose(got.translation, expected.translation, atol=1e-12)
    np.testing.assert_allclose(got.rotation, expected.rotation, atol=1e-12)


def test_latest_is_the_newest_time_every_dynamic_edge_of_the_chain_holds() -> None:
    buffer = robot()
    buffer.set_transform(parent='odom', child='base_link', stamp=6 * S, transform=yawed(0.0, [9.0, 0.0, 0.0]),
                         static=False)  # odometry ahead of map -> odom, whose newest is at 4 s
    got = buffer.lookup(target='map', source='base_link', stamp=LATEST)
    expected = buffer.lookup(target='map', source='base_link', stamp=4 * S)
    np.testing.assert_allclose(got.translation, expected.translation, atol=1e-12)
    assert buffer.newest_stamp(parent='odom', child='base_link') == 6 * S
    assert buffer.newest_stamp(parent='map', child='base_link') is None


def test_a_time_outside_a_dynamic_edge_is_an_extrapolation_error_that_names_the_edge() -> None:
    buffer = robot()
    with pytest.raises(ExtrapolationError, match=r"'odom' -> 'base_link' is known from 0.000 s to 4.000 s"):
        buffer.lookup(target='odom', source='camera', stamp=int(4.1 * S))
    with pytest.raises(ExtrapolationError):
        buffer.lookup(target='map', source='odom', stamp=-S)


def test_static_edges_hold_at_any_time() -> None:
    buffer = robot()
    got = buffer.lookup(target='base_link', source='camera', stamp=1000 * S)
    np.testing.assert_allclose(got.translation, [0.2, 0.0, 1.0])


def test_unknown_and_unconnected_frames_are_connectivity_errors() -> None:
    buffer = robot()
    with pytest.raises(ConnectivityError, match="frame 'base_footprint' does not exist"):
        buffer.lookup(target='map', source='base_footprint', stamp=S)
    buffer.set_transform(parent='world', child='marker', stamp=0, transform=yawed(0.0, [1, 1, 1]), static=True)
    with pytest.raises(ConnectivityError, match="'map' and 'world' are the roots"):
        buffer.lookup(target='world', source='camera', stamp=S)


def test_a_loop_of_frames_is_refused_at_lookup() -> None:
    buffer = TransformBuffer()
    buffer.set_transform(parent='a', child='b', stamp=0, transform=yawed(0.0, [1, 0, 0]), static=True)
    buffer.set_transform(parent='b', child='a', stamp=0, transform=yawed(0.0, [1, 0, 0]), static=True)
    with pytest.raises(ConnectivityError, match='loop'):
        buffer.lookup(target='a', source='b', stamp=0)


def test_history_older_than_the_cache_is_dropped() -> None:
    buffer = robot(cache_ns=2 * S)
    buffer.lookup(target='odom', source='base_link', stamp=2 * S)
    with pytest.raises(ExtrapolationError, match='known from 2.000 s'):
        buffer.lookup(target='odom', source='base_link', stamp=int(1.5 * S))


def test_samples_arriving_out_of_order_are_sorted_and_a_repeated_stamp_replaces() -> None:
    buffer = TransformBuffer()
    for second, x in ((2, 2.0), (0, 0.0), (1, 5.0), (1, 1.0)):
        buffer.set_transform(parent='odom', child='base_link', stamp=second * S, transform=yawed(0.0, [x, 0, 0]),
                             static=False)
    got = buffer.lookup(target='odom', source='base_link', stamp=int(1.5 * S))
    np.testing.assert_allclose(got.translation, [1.5, 0.0, 0.0], atol=1e-12)


def test_a_frame_given_a_new_parent_starts_afresh() -> None:
    buffer = robot()
    buffer.set_transform(parent='map', child='base_link', stamp=7 * S, transform=yawed(0.0, [3, 3, 0]), static=False)
    assert buffer.newest_stamp(parent='odom', child='base_link') is None
    got = buffer.lookup(target='map', source='camera', stamp=LATEST)
    np.testing.assert_allclose(got.translation, [3.2, 3.0, 1.0], atol=1e-12)


def test_an_edge_needs_two_frame_names() -> None:
    with pytest.raises(ValueError, match='two different frame names'):
        TransformBuffer().set_transform(parent='map', child='map', stamp=0, transform=yawed(0, [0, 0, 0]),
                                        static=True)
    with pytest.raises(ValueError, match='two different frame names'):
        TransformBuffer().set_transform(parent='', child='map', stamp=0, transform=yawed(0, [0, 0, 0]), static=True)
