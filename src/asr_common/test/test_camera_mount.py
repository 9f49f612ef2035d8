"""The camera's pose from the base's and the mount."""

from __future__ import annotations

import numpy as np
import pytest

from asr_common.camera_mount import FORWARD_OPTICAL_XYZW, Mount, base_goal, base_in_map, camera_in_map, mount_from
from asr_common.errors import ConfigError
from asr_common.geometry import OPTICAL_IN_BODY, Pose, body_rotation


def test_the_default_mount_looks_along_the_base_and_sits_above_it() -> None:
    mount = mount_from(xyz=[0.1, 0.0, 1.2], quaternion_xyzw=FORWARD_OPTICAL_XYZW)
    base = Pose(body_rotation(np.pi / 2), np.array([2.0, 3.0, 0.0]))  # the base faces +y
    camera = camera_in_map(base, mount)
    np.testing.assert_allclose(camera.position, [2.0, 3.1, 1.2], atol=1e-12)
    np.testing.assert_allclose(camera.forward, [0.0, 1.0, 0.0], atol=1e-12)  # optical z along the base's heading
    np.testing.assert_allclose(camera.rotation[:, 1], [0.0, 0.0, -1.0], atol=1e-12)  # optical y down


def test_base_in_map_undoes_camera_in_map() -> None:
    rng = np.random.default_rng(0)
    q = rng.normal(size=4)
    mount = mount_from(xyz=rng.normal(size=3), quaternion_xyzw=q / np.linalg.norm(q))
    camera = Pose(body_rotation(0.7, -0.2), rng.normal(size=3))
    again = camera_in_map(base_in_map(camera, mount), mount)
    np.testing.assert_allclose(again.rotation, camera.rotation, atol=1e-12)
    np.testing.assert_allclose(again.position, camera.position, atol=1e-12)


@pytest.mark.parametrize(('xyz', 'q'), [([0, 0], FORWARD_OPTICAL_XYZW), ([0, 0, float('nan')], FORWARD_OPTICAL_XYZW),
                                        ([0, 0, 1], [0, 0, 0, 0]), ([0, 0, 1], [0, 0, 0, 2]), ([0, 0, 1], [1, 0, 0])])
def test_a_malformed_mount_is_refused(xyz, q) -> None:
    with pytest.raises(ConfigError, match='camera mount'):
        mount_from(xyz=xyz, quaternion_xyzw=q)


def test_a_base_goal_puts_a_mounted_camera_at_the_view_with_the_base_level_on_the_floor() -> None:
    tilt = body_rotation(0.0, 0.15) @ OPTICAL_IN_BODY  # looking along x, pitched 0.15 rad down
    mount = Mount(tilt, np.array([0.12, -0.03, 1.2]))
    view = camera_in_map(Pose(body_rotation(2.1), np.array([1.0, -2.0, 0.0])), mount)
    goal = base_goal(view, mount)
    np.testing.assert_allclose(goal.rotation, body_rotation(2.1), atol=1e-12)  # yaw only: no roll, no pitch
    assert goal.position[2] == 0.0
    again = camera_in_map(goal, mount)
    np.testing.assert_allclose(again.position, view.position, atol=1e-12)
    np.testing.assert_allclose(again.rotation, view.rotation, atol=1e-12)


def test_a_view_the_mount_cannot_give_gets_the_base_under_it_looking_its_way() -> None:
    mount = mount_from(xyz=[0.0, 0.0, 1.2], quaternion_xyzw=FORWARD_OPTICAL_XYZW)
    view = Pose(body_rotation(-0.6, 0.4) @ OPTICAL_IN_BODY, np.array([3.0, 1.0, 0.7]))  # lower and pitched
    goal = base_goal(view, mount, floor_z=2.5)  # an upper storey's floor
    np.testing.assert_allclose(goal.rotation, body_rotation(-0.6), atol=1e-12)
    np.testing.assert_allclose(goal.position, [3.0, 1.0, 2.5], atol=1e-12)
