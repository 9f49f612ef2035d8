"""nav_monitor under fuzzed goals, Nav2 action statuses, odometry and map updates over real DDS: a goal Nav2
cannot follow ends its motion at once as rejected (as the simulated bridge answers it), odometry and map
updates it cannot use are dropped with one error line, the node keeps running, and the episode status
always says what a model of the monitor predicts.

The input comes from hypothesis (derandomized): goals NaN, infinite, without orientation or
1e30 m away, of any frame and stamp; Nav2 status arrays of 0 to 30 entries and of 10 000 with
status codes from -128 to 127, goal ids unknown, repeated in one array and of goals already
over, each array with one goal that ends the motion (so that every array has an answer to
wait for); odometry NaN, infinite, 1e30 m away, with zero quaternions or NaN covariances;
map updates of other episodes, with counts from 0 to 2^32-1 and stamps from 0 to 2^31 s.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pytest
from action_msgs.msg import GoalInfo, GoalStatus, GoalStatusArray
from asr_msgs.msg import EpisodeStatus, MapUpdated
from geometry_msgs.msg import PoseStamped
from hypothesis import Phase, given, settings
from hypothesis import strategies as st
from nav_msgs.msg import Odometry
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from asr_common.node_runtime import reliable_latched

sys.path.insert(0, str(Path(__file__).resolve().parent / 'support'))
from fuzz_waits import FuzzCounts, fuzz_counts, lines, print_counts, wait_for  # noqa: E402
from graph_fuzz import BAD_FLOATS, FUZZ, STATUS_STAMPS  # noqa: E402
from node_under_test import node_and_driver  # noqa: E402
from processes import Running  # noqa: E402
from ros_watch import Watcher  # noqa: E402

EPISODE, BUDGET = 'fuzz', 1000
ENDED = {4: EpisodeStatus.OUTCOME_REACHED, 5: EpisodeStatus.OUTCOME_BLOCKED, 6: EpisodeStatus.OUTCOME_BLOCKED}
BAD_GOALS = ('nan', 'inf_orientation', 'zero_quaternion', 'far')
GOOD_GOALS = ('good', 'non_unit_quaternion', 'odd_frame')
NO_SHRINK = (Phase.explicit, Phase.generate)  # a failure leaves the node and the model apart: shrinking would mislead
ACTION_STATUS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


class Model:
    """What the monitor's status must say after the input so far."""

    def __init__(self) -> None:
        self.motions, self.frames, self.done, self.path, self.ids = 0, 0, False, 0.0, 2**120
        self.position: np.ndarray | None = None
        self.listed: set[bytes] = set()  # the goals of Nav2's last status with codes action_msgs defines
        self.used: set[bytes] = set()  # every goal id sent so far
        self.refused = self.dropped_odometry = self.dropped_updates = self.unknown_codes = 0


class MonitorDriver(Watcher):
    """Plays the policy's goals, Nav2's action status, the odometry and the mapping's updates."""

    def __init__(self) -> None:
        super().__init__('nav_monitor_fuzz')
        self.statuses: list[EpisodeStatus] = []
        self.node.create_subscription(EpisodeStatus, 'episode_status', self.statuses.append, reliable_latched(100))
        self.goal = self.node.create_publisher(PoseStamped, 'goal', reliable_latched(100))
        self.nav = self.node.create_publisher(GoalStatusArray, 'navigate_to_pose/_action/status', ACTION_STATUS)
        self.odom = self.node.create_publisher(Odometry, 'odom', 50)
        self.updated = self.node.create_publisher(MapUpdated, 'map_updated', reliable_latched(10))

    def publishers(self):
        return self.goal, self.nav, self.odom, self.updated


class Monitor(NamedTuple):
    """A running nav_monitor, the driver that plays its inputs, the model of it, and what the tests counted: the
    goals (those of the goal fuzz apart), Nav2 statuses, odometry and map updates sent, crashes and hangs."""

    node: Running
    driver: MonitorDriver
    model: Model
    counts: FuzzCounts


@pytest.fixture(scope='module')
def monitor(tmp_path_factory):
    argv = ['nav_monitor', '--ros-args', '-p', f'episode_id:={EPISODE}', '-p', f'frame_budget:={BUDGET}',
            '-p', 'stuck_timeout:=1000000.0',  # no motion ends by the clock: only by what the test sends
            '-p', 'settle_timeout:=0.0',  # nor waits for a keyframe (test_nav_monitor.py covers the settling)
            '-p', 'goal_interface:=goal_pose']  # Nav2's word from its action status, which the test fuzzes
    with node_and_driver(argv, log=tmp_path_factory.mktemp('fuzz') / 'nav_monitor.log', ready='waiting for a goal',
                         driver=MonitorDriver, connected=lambda d: d.statuses and all(
                             p.get_subscription_count() for p in d.publishers())) as (node, driver):
        counts = fuzz_counts('goals', 'fuzzed_goals', 'nav_statuses', 'odometry', 'map_updates', 'refused', 'dropped')
        yield Monitor(node, driver, Model(), counts)
        print_counts('nav_monitor', counts)


def stamped(msg, data):
    msg.header.stamp.sec, msg.header.stamp.nanosec = data.draw(STATUS_STAMPS['sec']), data.draw(
        STATUS_STAMPS['nanosec'])
    return msg


def goal_message(how: str, data) -> PoseStamped:
    goal = stamped(PoseStamped(), data)
    goal.header.frame_id = data.draw(st.text(max_size=50)) if how == 'odd_frame' else 'map'
    p, q = goal.pose.position, goal.pose.orientation
    p.x, p.y, p.z = data.draw(st.lists(st.floats(-20, 20), min_size=3, max_size=3))
    q.w = 1.0
    if how == 'nan':
        setattr(p, data.draw(st.sampled_from('xyz')), data.draw(BAD_FLOATS))
    elif how == 'inf_orientation':
        setattr(q, data.draw(st.sampled_from('xyzw')), data.draw(BAD_FLOATS))
    elif how == 'zero_quaternion':
        q.w = 0.0
    elif how == 'far':
        setattr(p, data.draw(st.sampled_from('xyz')), data.draw(st.sampled_from([1e30, -3e38, 1.7e308])))
    elif how == 'non_unit_quaternion':
        q.x, q.w = 0.5, data.draw(st.sampled_from([1e-6, 3.0, 1e30]))
    return goal


def fresh_id(model: Model, entries: list[tuple[bytes, int]]) -> bytes:
    """A goal id never sent and not in ``entries``."""
    taken = model.used | {goal for goal, _ in entries}
    model.ids += 1
    while (goal := model.ids.to_bytes(16, 'big')) in taken:
        model.ids += 1
    return goal


def status_entries(model: Model, data) -> tuple[list[tuple[bytes, int]], int]:
    """Fuzzed (goal id, code) entries around the motion's own goal, which ends it, and that goal's code.

    Before the motion's goal only goals Nav2 listed last time or entries of codes action_msgs does not
    define (both ignored); a new goal there would be the motion's. After it, anything."""
    size = data.draw(st.one_of(st.integers(0, 30), st.just(10_000)))
    before, after = [], []
    if size == 10_000:
        rng = np.random.default_rng(data.draw(st.integers(0, 2**16)))
        after = [(bytes(i), int(c)) for i, c in zip(rng.integers(0, 256, (size, 16), dtype=np.uint8),
                                                    rng.integers(-128, 128, size))]
    else:
        listed = sorted(model.listed)[-50:]
        for _ in range(size):
            # The same draws whatever was listed so far: hypothesis replays a case after more statuses.
            source = data.draw(st.sampled_from(['new', 'new', 'listed', 'repeat']))
            new, pick = data.draw(st.binary(min_size=16, max_size=16)), data.draw(st.integers(0, 49))
            code, early = data.draw(st.one_of(st.integers(0, 6), st.integers(-128, 127))), data.draw(st.booleans())
            drawn = before + after
            if source == 'listed' and listed:
                goal = listed[pick % len(listed)]
            elif source == 'repeat' and drawn:
                goal = drawn[pick % len(drawn)][0]
            else:
                goal = new
            ignored = goal in model.listed or not 0 <= code <= 6
            (before if early and ignored else after).append((goal, code))
    code = data.draw(st.sampled_from(sorted(ENDED)))
    return [*before, (fresh_id(model, before + after), code), *after], code


def nav_status(entries: list[tuple[bytes, int]], *, sec: int = 0, nanosec: int = 0) -> GoalStatusArray:
    """Nav2's status array of ``entries``, each goal accepted at ``sec``.``nanosec``."""
    array = GoalStatusArray()
    for goal, code in entries:
        info = GoalInfo()
        info.goal_id.uuid = list(goal)
        info.stamp.sec, info.stamp.nanosec = sec, nanosec
        array.status_list.append(GoalStatus(goal_info=info, status=code))
    return array


def take_status(model: Model, entries: list[tuple[bytes, int]]) -> None:
    """What the monitor keeps of a status: the goals it lists with codes action_msgs defines."""
    model.listed = {goal for goal, code in entries if 0 <= code <= 6}
    model.used |= {goal for goal, _ in entries}


def last_status(driver: MonitorDriver, **fields) -> bool:
    return bool(driver.statuses) and all(getattr(driver.statuses[-1], k) == v for k, v in fields.items())


def start_motion(monitor: Monitor, goal: PoseStamped) -> None:
    node, driver, model, counts = monitor
    driver.goal.publish(goal)
    model.motions += 1
    counts['goals'] += 1
    wait_for(driver, node, counts, lambda: last_status(driver, motions=model.motions),
             f'the status of goal {model.motions}')


def end_motion(monitor: Monitor, data) -> None:
    """Send a fuzzed Nav2 status that ends the motion; check the outcome and the path length."""
    node, driver, model, counts = monitor
    entries, code = status_entries(model, data)
    outcome = ENDED[code]
    take_status(model, entries)
    driver.nav.publish(nav_status(entries, sec=data.draw(STATUS_STAMPS['sec']),
                                  nanosec=data.draw(STATUS_STAMPS['nanosec'])))
    counts['nav_statuses'] += 1
    model.unknown_codes += any(not 0 <= code <= 6 for _, code in entries)
    wait_for(driver, node, counts, lambda: last_status(driver, motions=model.motions,
                                                        motion=EpisodeStatus.MOTION_IDLE),
             f'the end of motion {model.motions} by a Nav2 status of {len(entries)} goals')
    status = driver.statuses[-1]
    assert status.last_outcome == outcome, status.message
    assert status.path_length == pytest.approx(model.path, rel=1e-9, abs=1e-9)
    assert node.output().count('unknown status code') == model.unknown_codes


@pytest.mark.fuzz
@settings(FUZZ, max_examples=60, phases=NO_SHRINK)
@given(how=st.sampled_from([*BAD_GOALS, *GOOD_GOALS]), data=st.data())
def test_a_goal_starts_a_motion_or_is_refused_and_nav2_statuses_end_it(monitor, how: str, data) -> None:
    node, driver, model, counts = monitor
    counts['fuzzed_goals'] += 1
    start_motion(monitor, goal_message(how, data))
    if how in BAD_GOALS:
        model.refused += 1
        counts['refused'] += 1
        status = driver.statuses[-1]
        assert (status.motion, status.last_outcome) == (EpisodeStatus.MOTION_IDLE, EpisodeStatus.OUTCOME_REJECTED), \
            status.message
        assert node.output().count(f'goal {model.motions} refused') == 1
        return
    wait_for(driver, node, counts, lambda: last_status(driver, motions=model.motions,
                                                        motion=EpisodeStatus.MOTION_MOVING),
             f'motion {model.motions} moving')
    end_motion(monitor, data)


ODOMETRY = ('good', 'zero_quaternion', 'covariance', 'odd_frame', 'nan', 'inf', 'far')
DROPPED_ODOMETRY = ('nan', 'inf', 'far')


def odometry(how: str, data) -> tuple[Odometry, np.ndarray]:
    odom = stamped(Odometry(), data)
    odom.header.frame_id, odom.child_frame_id = 'odom', 'base_link'
    position = np.array(data.draw(st.lists(st.floats(-20, 20), min_size=3, max_size=3)))
    if how in ('nan', 'inf', 'far'):
        values = {'nan': [math.nan], 'inf': [math.inf, -math.inf], 'far': [1e30, -3e38, 1.7e308, 2e6]}[how]
        position[data.draw(st.integers(0, 2))] = data.draw(st.sampled_from(values))
    p, q = odom.pose.pose.position, odom.pose.pose.orientation
    p.x, p.y, p.z = (float(v) for v in position)
    q.w = 0.0 if how == 'zero_quaternion' else 1.0  # the monitor reads only the position
    if how == 'covariance':
        odom.pose.covariance = [math.nan] * 36
        odom.twist.twist.linear.x = math.inf
    elif how == 'odd_frame':
        odom.header.frame_id, odom.child_frame_id = data.draw(st.text(max_size=50)), data.draw(st.text(max_size=50))
    return odom, position


@pytest.mark.fuzz
@settings(FUZZ, max_examples=30, phases=NO_SHRINK)
@given(kinds=st.lists(st.sampled_from(ODOMETRY), min_size=1, max_size=6), data=st.data())
def test_odometry_it_cannot_use_is_dropped_and_the_path_length_sums_the_rest(monitor, kinds, data) -> None:
    node, driver, model, counts = monitor
    for how in [*kinds, 'nan']:  # the last one, dropped, says when the node has taken them all
        odom, position = odometry(how, data)
        driver.odom.publish(odom)
        counts['odometry'] += 1
        if how in DROPPED_ODOMETRY:
            model.dropped_odometry += 1
            counts['dropped'] += 1
        else:
            model.path += 0.0 if model.position is None else float(np.linalg.norm(position - model.position))
            model.position = position
    wait_for(driver, node, counts, lines(node, 'Dropped an odometry message', model.dropped_odometry),
             f'the error line of dropped odometry message {model.dropped_odometry}')
    start_motion(monitor, goal_message('good', data))  # its status shows the path length
    assert driver.statuses[-1].path_length == pytest.approx(model.path, rel=1e-9, abs=1e-9)
    end_motion(monitor, data)


@pytest.mark.fuzz
@settings(FUZZ, max_examples=40, phases=NO_SHRINK)
@given(episode=st.one_of(st.just(EPISODE), st.just(''), st.text(max_size=300)),
       kind=st.sampled_from(['next'] * 6 + ['same', 'fewer', 'zero', 'huge']), data=st.data())
def test_a_map_update_of_another_episode_or_fewer_frames_is_dropped(monitor, episode: str, kind: str, data) -> None:
    node, driver, model, counts = monitor
    count = {'next': model.frames + data.draw(st.integers(1, 5)), 'same': model.frames,
             'fewer': model.frames - data.draw(st.integers(1, 3)), 'zero': 0, 'huge': 2**32 - 1}[kind]
    if count < 0 or count > 2**32 - 1:
        count = model.frames
    driver.updated.publish(stamped(MapUpdated(episode_id=episode, frames_integrated=count,
                                              frames_dropped=data.draw(st.integers(0, 2**32 - 1)),
                                              update_time=data.draw(st.floats())), data))
    counts['map_updates'] += 1
    if episode not in ('', EPISODE) or count < model.frames:
        model.dropped_updates += 1
        counts['dropped'] += 1
        wait_for(driver, node, counts, lines(node, 'Dropped a map update', model.dropped_updates),
                 f'the error line of dropped map update {model.dropped_updates}')
    elif count > model.frames:
        model.frames, model.done = count, model.done or count >= BUDGET
        wait_for(driver, node, counts, lambda: last_status(driver, frames_used=count),
                 f'the status of {count} keyframes')
        status = driver.statuses[-1]
        assert status.done == model.done and status.motions == model.motions, status.message
        assert status.done_reason == (EpisodeStatus.REASON_BUDGET if model.done else EpisodeStatus.REASON_RUNNING)


@pytest.mark.fuzz
def test_after_the_fuzz_a_goal_and_its_nav2_status_give_the_expected_status(monitor) -> None:
    node, driver, model, counts = monitor
    if not counts['fuzzed_goals']:
        test_a_goal_starts_a_motion_or_is_refused_and_nav2_statuses_end_it(monitor)
    if not counts['odometry']:
        test_odometry_it_cannot_use_is_dropped_and_the_path_length_sums_the_rest(monitor)
    if not counts['map_updates']:
        test_a_map_update_of_another_episode_or_fewer_frames_is_dropped(monitor)
    assert counts['goals'] >= 60 and counts['odometry'] >= 30 and counts['map_updates'] >= 40, counts
    goal = PoseStamped()
    goal.header.frame_id, goal.pose.position.x, goal.pose.orientation.w = 'map', 1.0, 1.0
    start_motion(monitor, goal)
    last = [(fresh_id(model, []), GoalStatus.STATUS_SUCCEEDED)]
    driver.nav.publish(nav_status(last))
    take_status(model, last)  # listed, for a fuzzed status after this test that repeats it
    wait_for(driver, node, counts, lambda: last_status(driver, motions=model.motions,
                                                        motion=EpisodeStatus.MOTION_IDLE), 'the end of the last motion')
    status = driver.statuses[-1]
    assert status.last_outcome == EpisodeStatus.OUTCOME_REACHED, status.message
    assert math.isfinite(status.path_length) and status.path_length == pytest.approx(model.path)
    assert (status.frames_used, status.done) == (model.frames, model.done)
    out = node.output()
    assert out.count('Dropped an odometry message') == model.dropped_odometry and 'Traceback' not in out
    assert out.count('Dropped a map update') == model.dropped_updates and out.count('refused') == model.refused

