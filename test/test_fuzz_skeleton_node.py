"""The skeleton node under fuzzed map clouds, map updates, camera poses and decision requests over real DDS: every
request is answered (a partial graph with the reason when the map or the pose is unusable), a camera pose that is
not finite is dropped with a log line, the node keeps running, and a good map afterwards gives a graph again.

Each example is one map update whose clouds are those of a small mapped wall with one
cloud corrupted (hypothesis, derandomized): its data cut short, its point step or a field
wrong, points NaN or kilometres away, dimensions far beyond its data; or a request whose
robot pose is not finite. No scoring service runs, so a usable map gives a graph without
candidates ("the score_viewpoints service is not up"). The fuzzed statuses go to a node of
their own: one may begin an episode that the other tests' requests do not name.
"""

from __future__ import annotations

import math
import sys
from contextlib import contextmanager
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pytest
from asr_msgs.msg import DecisionRequest, EpisodeStatus, MapUpdated, TopoGraph
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from hypothesis import given, settings
from hypothesis import strategies as st
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header

from asr_common import names
from asr_common.episodes import MAX_AHEAD_NS
from asr_common.geometry import camera_pose
from asr_common.node_runtime import reliable_latched
from asr_common.ros_convert import pose_msg

sys.path.insert(0, str(Path(__file__).resolve().parent / 'support'))
from graph_fuzz import FUZZ, STATUS_STAMPS, publish_fuzzed_status, status_at  # noqa: E402
from node_under_test import NodeFixture, Turns, node_and_driver  # noqa: E402
from processes import Running  # noqa: E402
from ros_watch import Watcher  # noqa: E402
from wall_map import wall_clouds  # noqa: E402

ROBOT = camera_pose(np.array([0.45, 0.15, 1.05]), yaw=0.0)
MAP_CLOUDS = ('occupancy', 'free_space', 'frontiers', 'rois')
CORRUPTIONS = ('truncated', 'point_step', 'no_x', 'float64_x', 'offset', 'huge_width', 'nan_point', 'far_point',
               'big_endian')


def corrupt(cloud: PointCloud2, how: str, data) -> None:
    x = next(f for f in cloud.fields if f.name == 'x')
    raw = bytearray(cloud.data)
    if how == 'truncated':
        cloud.data = bytes(raw[:data.draw(st.integers(0, max(len(raw) - 1, 0)))])
    elif how == 'point_step':
        cloud.point_step = data.draw(st.sampled_from([0, 1, 3, cloud.point_step + 4, 2**31]))
    elif how == 'no_x':
        cloud.fields = [f for f in cloud.fields if f.name != 'x']
    elif how == 'float64_x':
        x.datatype = 8
    elif how == 'offset':
        x.offset = data.draw(st.sampled_from([cloud.point_step - 2, cloud.point_step, 2**31]))
    elif how == 'huge_width':
        cloud.width = data.draw(st.sampled_from([cloud.width + 1, 2**31, 2**32 - 1]))
    elif how in ('nan_point', 'far_point') and cloud.width:
        value = data.draw(st.sampled_from([math.nan, math.inf]) if how == 'nan_point'
                          else st.sampled_from([1e4, -1e6, 3e38]))
        row = data.draw(st.integers(0, cloud.width - 1))
        raw[row * cloud.point_step + x.offset: row * cloud.point_step + x.offset + 4] = np.float32(value).tobytes()
        cloud.data = bytes(raw)
    elif how == 'big_endian':
        cloud.is_bigendian = True


class SkeletonDriver(Watcher):
    """Plays the mapping node's clouds and the policy's requests to a running skeleton node."""

    def __init__(self) -> None:
        super().__init__('skeleton_fuzz')
        latched = reliable_latched(1)
        self.graphs: dict[int, TopoGraph] = {}
        self.node.create_subscription(TopoGraph, names.GRAPH, lambda g: self.graphs.__setitem__(g.step_id, g),
                                      reliable_latched(100))
        self.clouds = {n: self.node.create_publisher(PointCloud2, n, latched) for n in MAP_CLOUDS}
        self.updated = self.node.create_publisher(MapUpdated, names.MAP_UPDATED, latched)
        self.requests = self.node.create_publisher(DecisionRequest, names.DECISION_REQUEST, reliable_latched(100))
        self.status = self.node.create_publisher(EpisodeStatus, names.EPISODE_STATUS, reliable_latched(100))
        self.pose = self.node.create_publisher(PoseStamped, names.CAMERA_POSE, reliable_latched(100))
        self.step = 0
        self.stamp = 0

    def publish_map(self, clouds: dict[str, PointCloud2], *, pose_stamp: Time | None = None) -> None:
        """The map of one more frame, and the camera pose of that frame (stamped as the map unless ``pose_stamp``)."""
        self.stamp += 1
        header = Header(frame_id='map')
        header.stamp.sec = self.stamp
        self.pose.publish(PoseStamped(header=Header(frame_id='map', stamp=pose_stamp or header.stamp),
                                      pose=pose_msg(ROBOT)))
        for name, cloud in clouds.items():
            cloud.header = header
            self.clouds[name].publish(cloud)
        self.updated.publish(MapUpdated(header=header, frames_integrated=self.stamp))

    def ask(self, node, robot_pose, *, frames: int | None = None) -> TopoGraph:
        """A request for the latest map (or for ``frames`` frames); the graph that answers it (fails if the node dies
        first)."""
        self.step += 1
        self.requests.publish(DecisionRequest(episode_id='fuzz', step_id=self.step,
                                              frames_required=self.stamp if frames is None else frames,
                                              robot_pose=robot_pose))

        def answered() -> bool:
            assert node.process.poll() is None, f'the skeleton node died:\n{node.output()[-3000:]}'
            return self.step in self.graphs
        self.spin_until(answered, timeout=120)
        return self.graphs[self.step]


class Skeleton(NamedTuple):
    """A running skeleton node, the driver that plays the mapping node and the policy to it, and what the tests have
    sent it: corrupted maps, requests with a bad pose, camera poses that are not finite, map updates, statuses."""

    node: Running
    driver: SkeletonDriver
    tried: dict[str, int]


@contextmanager
def skeleton_node(folder: Path):
    """A skeleton node that has answered a request on a good map (a request waits for a map), and its driver."""
    argv = ['skeleton', '--ros-args', '-p', 'map_timeout:=60.0', '-p', 'sync_timeout:=30.0']
    with node_and_driver(argv, log=folder / 'skeleton.log', ready='Skeleton graphs',
                         driver=SkeletonDriver, connected=lambda d: d.requests.get_subscription_count() > 0 and
                         d.status.get_subscription_count() > 0 and d.pose.get_subscription_count() > 0 and
                         all(p.get_subscription_count() for p in d.clouds.values())) as (node, driver):
        driver.publish_map(good_map())
        assert len(driver.ask(node, pose_msg(ROBOT)).node_positions) > 1
        yield Skeleton(node, driver, dict.fromkeys(['maps', 'requests', 'poses', 'updates', 'statuses'], 0))


def good_map() -> dict[str, PointCloud2]:
    """The clouds of a small mapped wall that the node takes."""
    return {name: cloud for name, cloud in wall_clouds().items() if name in MAP_CLOUDS}


@pytest.fixture(scope='module')
def turns():
    """The module's skeleton nodes take turns: one runs at a time."""
    with Turns() as node_turns:
        yield node_turns


@pytest.fixture(scope='module')
def skeleton(tmp_path_factory, turns) -> NodeFixture[Skeleton]:
    """The node of the map, request, pose and map update fuzz."""
    return NodeFixture(lambda: skeleton_node(tmp_path_factory.mktemp('fuzz_maps')), turns)


@pytest.fixture(scope='module')
def skeleton_for_statuses(tmp_path_factory, turns) -> NodeFixture[Skeleton]:
    """The node of the status fuzz: after a status of another episode, the requests of the other tests (episode
    'fuzz') would wait."""
    return NodeFixture(lambda: skeleton_node(tmp_path_factory.mktemp('fuzz_statuses')), turns)


@pytest.mark.fuzz
@settings(FUZZ, max_examples=60)
@given(cloud=st.sampled_from(MAP_CLOUDS), how=st.sampled_from(CORRUPTIONS), data=st.data())
def test_a_corrupted_map_cloud_gets_a_partial_graph_and_the_node_keeps_running(skeleton, cloud: str, how: str,
                                                                              data) -> None:
    node, driver, tried = skeleton.running()
    clouds = good_map()
    corrupt(clouds[cloud], how, data)
    driver.publish_map(clouds)
    tried['maps'] += 1
    graph = driver.ask(node, pose_msg(ROBOT))
    assert graph.status  # partial, with its reason: the map is unusable, or (usable) nothing scored it


@pytest.mark.fuzz
@settings(FUZZ, max_examples=12)
@given(value=st.sampled_from([math.nan, math.inf, -math.inf]), field=st.sampled_from(['x', 'y', 'z', 'w']))
def test_a_request_whose_robot_pose_is_not_finite_gets_a_partial_graph(skeleton, value: float, field: str) -> None:
    node, driver, tried = skeleton.running()
    pose = pose_msg(ROBOT)
    setattr(pose.orientation if field == 'w' else pose.position, field, value)
    tried['requests'] += 1
    graph = driver.ask(node, pose)
    assert graph.partial and 'robot pose' in graph.status, graph.status


@pytest.mark.fuzz
@settings(FUZZ, max_examples=12)
@given(value=st.sampled_from([math.nan, math.inf, -math.inf]), field=st.sampled_from(['x', 'y', 'z']))
def test_a_camera_pose_that_is_not_finite_is_dropped_with_a_log_line(skeleton, value: float, field: str) -> None:
    node, driver, tried = skeleton.running()
    pose = PoseStamped(pose=pose_msg(ROBOT))
    setattr(pose.pose.position, field, value)
    driver.pose.publish(pose)
    tried['poses'] += 1

    def logged() -> bool:
        assert node.process.poll() is None, f'the skeleton node died:\n{node.output()[-3000:]}'
        return node.output().count('Dropped a camera pose') >= tried['poses']
    driver.spin_until(logged, timeout=60)


UPDATES = st.fixed_dictionaries({
    'episode_id': st.text(max_size=200), 'frames_integrated': st.integers(0, 2**32 - 1),
    'frames_dropped': st.integers(0, 2**32 - 1), 'num_gaussians': st.integers(0, 2**32 - 1),
    'update_time': st.floats(allow_nan=True, allow_infinity=True),
    'sec': st.integers(10**6, 2**31 - 2),  # past the driver's map stamps (1, 2, ...), before the last status's
})


@pytest.mark.fuzz
@settings(FUZZ, max_examples=30)
@given(fields=UPDATES)
def test_map_updates_of_any_content_without_their_clouds_are_held_or_left_out(skeleton, fields: dict) -> None:
    node, driver, tried = skeleton.running()
    update = MapUpdated(**{k: v for k, v in fields.items() if k != 'sec'})
    update.header.stamp.sec = fields['sec']
    driver.updated.publish(update)
    tried['updates'] += 1
    assert node.process.poll() is None, node.output()[-3000:]


@pytest.mark.fuzz
def test_after_the_fuzz_a_good_map_gives_a_graph_again(skeleton) -> None:
    for fuzz, kind in ((test_a_corrupted_map_cloud_gets_a_partial_graph_and_the_node_keeps_running, 'maps'),
                       (test_a_request_whose_robot_pose_is_not_finite_gets_a_partial_graph, 'requests'),
                       (test_a_camera_pose_that_is_not_finite_is_dropped_with_a_log_line, 'poses'),
                       (test_map_updates_of_any_content_without_their_clouds_are_held_or_left_out, 'updates')):
        if not skeleton.running().tried[kind]:
            fuzz(skeleton)
    node, driver, tried = skeleton.running()
    assert tried['maps'] >= 60 and tried['requests'] > 0, tried
    assert tried['poses'] >= 9 and tried['updates'] >= 30, tried  # every value in every coordinate
    driver.publish_map(good_map())
    graph = driver.ask(node, pose_msg(ROBOT))
    assert len(graph.node_positions) > 1 and 'score_viewpoints service is not up' in graph.status, graph.status
    refused = node.output().count('cannot read the map or the robot pose')
    print(f"skeleton node: {tried['maps']} corrupted maps, {tried['requests']} requests with a bad pose, {refused} "
          f"refused; {tried['poses']} camera poses not finite, each dropped; {tried['updates']} fuzzed map updates")


@pytest.mark.fuzz
@settings(FUZZ, max_examples=30)
@given(episode=st.text(max_size=300), **STATUS_STAMPS)
def test_statuses_of_any_episode_id_and_stamp_are_taken_or_ignored(skeleton_for_statuses, episode, sec,
                                                                    nanosec) -> None:
    node, driver, tried = skeleton_for_statuses.running()
    publish_fuzzed_status(driver.status, node, tried, status_at(sec, nanosec, episode_id=episode))


@pytest.mark.fuzz
def test_after_the_statuses_the_episode_they_end_on_gets_its_graphs(skeleton_for_statuses) -> None:
    if not skeleton_for_statuses.running().tried['statuses']:
        test_statuses_of_any_episode_id_and_stamp_are_taken_or_ignored(skeleton_for_statuses)
    node, driver, tried = skeleton_for_statuses.running()
    assert tried['statuses'] >= 30, tried
    # Stamped as late as the node takes a status (MAX_AHEAD_NS past the newest message it saw, the fixture's pose
    # at 1 s): at or after every fuzzed one it took, so it opens the requests' episode.
    latest = divmod(10**9 + MAX_AHEAD_NS, 10**9)
    driver.status.publish(status_at(*latest, episode_id='fuzz'))
    driver.publish_map(good_map(), pose_stamp=Time(sec=latest[0], nanosec=latest[1]))  # the episode's first frame
    graph = driver.ask(node, pose_msg(ROBOT), frames=1)
    assert len(graph.node_positions) > 1, graph.status
    print(f"skeleton node: {tried['statuses']} fuzzed statuses, then a graph for the episode they end on")
