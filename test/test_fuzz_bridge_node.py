"""The simulated bridge under fuzzed goals, plans and reset requests over real DDS: each one is refused with its
reason (or, where it is still a reachable pose, followed), the node keeps running, and a good goal afterwards
is followed.

The goals and plans come from hypothesis (derandomized): poses that are NaN, infinite,
without orientation or kilometres away, empty and oversized plans, frames other than
the map; the resets name unknown scenes or start poses in a wall.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pytest
from asr_msgs.msg import EpisodeStatus
from asr_msgs.srv import ResetEpisode
from geometry_msgs.msg import PoseStamped
from hypothesis import given, settings
from hypothesis import strategies as st
from nav_msgs.msg import Path as PathMsg

from asr_common import names
from asr_common.geometry import camera_pose
from asr_common.node_runtime import reliable_latched
from asr_common.ros_convert import pose_msg
from asr_sim_bridge.sim.builtin_scenes import builtin_scene

sys.path.insert(0, str(Path(__file__).resolve().parent / 'support'))
from graph_fuzz import FUZZ  # noqa: E402
from node_under_test import node_and_driver  # noqa: E402
from processes import Running  # noqa: E402
from ros_watch import Watcher  # noqa: E402

SCENE = builtin_scene('two_room', 0)
HOME = SCENE.start_pose
BAD = ('nan', 'inf', 'no_orientation', 'far', 'odom_frame', 'in_a_wall')


def bad_pose(how: str, data) -> tuple[object, str]:
    """A goal pose message broken as ``how`` says, and the frame it is given in."""
    pose = pose_msg(camera_pose(HOME.position + [0.3, 0.0, 0.0], yaw=0.0))
    if how == 'nan':
        setattr(pose.position, data.draw(st.sampled_from('xyz')), math.nan)
    elif how == 'inf':
        setattr(pose.orientation, data.draw(st.sampled_from('xyzw')), data.draw(st.sampled_from([math.inf, -math.inf])))
    elif how == 'no_orientation':
        pose.orientation.x = pose.orientation.y = pose.orientation.z = pose.orientation.w = 0.0
    elif how == 'far':
        pose.position.x = data.draw(st.sampled_from([1e4, -1e9, 3e38]))
    elif how == 'in_a_wall':
        pose.position.z = -5.0  # under the floor
    return pose, 'odom' if how == 'odom_frame' else 'map'


class BridgeDriver(Watcher):
    def __init__(self) -> None:
        super().__init__('bridge_fuzz')
        self.statuses: list[EpisodeStatus] = []
        self.node.create_subscription(EpisodeStatus, names.EPISODE_STATUS, self.statuses.append, reliable_latched(200))
        self.goal = self.node.create_publisher(PoseStamped, 'goal_pose', 10)
        self.plan = self.node.create_publisher(PathMsg, names.PLAN, 10)
        self.reset = self.node.create_client(ResetEpisode, 'reset_episode')

    def motions_over(self, count: int, node) -> None:
        """Spin until the bridge has ended ``count`` motions and is idle (fails at once if it died)."""
        def over() -> bool:
            assert node.process.poll() is None, f'the bridge died:\n{node.output()[-3000:]}'
            s = self.statuses[-1] if self.statuses else None
            return s is not None and s.motions >= count and s.motion == EpisodeStatus.MOTION_IDLE
        try:
            self.spin_until(over, timeout=60)
        except AssertionError:
            last = self.statuses[-1]
            raise AssertionError(f'{count} motions sent, the last status: {last.motions} motions, motion '
                                 f'{last.motion}, {last.message!r}') from None


class Bridge(NamedTuple):
    """A running bridge, the driver that plays the policy to it, and what the tests have sent: motions (malformed
    goals and plans, odd plans, good goals), and bad resets."""

    node: Running
    driver: BridgeDriver
    sent: dict[str, int]


@pytest.fixture(scope='module')
def bridge(tmp_path_factory):
    argv = ['sim_bridge', '--ros-args', '-p', 'scene:=two_room', '-p', 'width:=32', '-p', 'height:=32',
            '-p', 'publish_points:=false', '-p', 'frame_budget:=100000', '-p', 'wait_for_subscribers:=0']
    with node_and_driver(argv, log=tmp_path_factory.mktemp('fuzz') / 'bridge.log', ready="Scene 'two_room'",
                         driver=BridgeDriver, connected=lambda d: d.goal.get_subscription_count() and
                         d.plan.get_subscription_count() and d.statuses) as (node, driver):
        yield Bridge(node, driver, {'motions': 0, 'malformed': 0, 'odd_plans': 0, 'resets': 0})


@pytest.mark.fuzz
@settings(FUZZ, max_examples=40)
@given(how=st.sampled_from(BAD), as_plan=st.booleans(), data=st.data())
def test_a_malformed_goal_or_plan_is_refused_and_the_bridge_keeps_running(bridge, how: str, as_plan: bool,
                                                                        data) -> None:
    node, driver, sent = bridge
    pose, frame = bad_pose(how, data)
    before = data.draw(st.integers(0, 3))  # good waypoints before it (drawn first: a draw may end the example)
    if as_plan:
        plan = PathMsg(poses=[PoseStamped(pose=p) for p in [*[pose_msg(HOME)] * before, pose]])
        plan.header.frame_id = frame
        driver.plan.publish(plan)
    else:
        goal = PoseStamped(pose=pose)
        goal.header.frame_id = frame
        driver.goal.publish(goal)
    sent['motions'] += 1
    sent['malformed'] += 1
    driver.motions_over(sent['motions'], node)
    status = driver.statuses[-1]
    assert status.last_outcome == EpisodeStatus.OUTCOME_REJECTED, status.message


@pytest.mark.slow
@pytest.mark.fuzz
@settings(FUZZ, max_examples=12)
@given(plan=st.sampled_from(['empty', 'oversized']))
def test_an_empty_or_oversized_plan_is_refused(bridge, plan: str) -> None:
    node, driver, sent = bridge
    sent['motions'] += 1
    sent['odd_plans'] += 1
    count = 0 if plan == 'empty' else 100_000
    message = PathMsg(poses=[PoseStamped(pose=pose_msg(HOME))] * count)
    message.header.frame_id = 'map'
    driver.plan.publish(message)
    driver.motions_over(sent['motions'], node)
    assert driver.statuses[-1].last_outcome == EpisodeStatus.OUTCOME_REJECTED, driver.statuses[-1].message


@pytest.mark.fuzz
@settings(FUZZ, max_examples=8)
@given(scene=st.sampled_from(['no_such_scene', '/no/such/mesh.ply', '']), in_a_wall=st.booleans())
def test_a_bad_reset_is_refused_and_leaves_the_episode_as_it_was(bridge, scene: str, in_a_wall: bool) -> None:
    node, driver, sent = bridge
    if not scene and not in_a_wall:
        return  # a valid reset
    before = driver.statuses[-1].episode_id
    request = ResetEpisode.Request(episode_id='never', scene=scene, seed=0, use_start_pose=in_a_wall,
                                   start_pose=pose_msg(camera_pose(np.array([0.0, 0.0, -5.0]), yaw=0.0)))
    answer = driver.call(driver.reset, request)
    sent['resets'] += 1
    assert not answer.success and answer.message and node.process.poll() is None
    driver.spin_until(lambda: driver.statuses[-1].episode_id == before, timeout=10)


@pytest.mark.fuzz
def test_after_the_fuzz_a_good_goal_is_followed(bridge) -> None:
    node, driver, sent = bridge
    if not sent['malformed']:
        test_a_malformed_goal_or_plan_is_refused_and_the_bridge_keeps_running(bridge)
    if not sent['odd_plans']:
        test_an_empty_or_oversized_plan_is_refused(bridge)
    if not sent['resets']:
        test_a_bad_reset_is_refused_and_leaves_the_episode_as_it_was(bridge)
    assert sent['motions'] >= 40 and sent['resets'] > 0, sent
    refused = sent['motions']
    # There and back: the robot is at the start again, where the odd plans lead, so that their fuzz holds after this.
    for pose in (camera_pose(HOME.position + [0.3, 0.0, 0.0], yaw=0.0), HOME):
        goal = PoseStamped(pose=pose_msg(pose))
        goal.header.frame_id = 'map'
        sent['motions'] += 1
        driver.goal.publish(goal)
        driver.motions_over(sent['motions'], node)
        assert driver.statuses[-1].last_outcome == EpisodeStatus.OUTCOME_REACHED, driver.statuses[-1].message
    print(f"bridge: {refused} malformed goals and plans, {sent['resets']} bad resets, each refused")
