"""The skeleton node over real DDS: a two-storey map gives a graph across both floors; bad cases give partial graphs."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
from asr_msgs.msg import BevImage, DecisionRequest, EpisodeStatus, MapUpdated, TopoGraph
from asr_msgs.srv import ScoreViewpoints
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path as PathMsg
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header
from visualization_msgs.msg import Marker, MarkerArray

from asr_common.geometry import camera_pose
from asr_common.launch_substitutions import package_share
from asr_common.ros_convert import pose_msg
from asr_sim_bridge.sim.builtin_scenes import CAMERA_HEIGHT, builtin_scene
from asr_sim_bridge.sim.tour import VoxelPaths, look_around, with_headings

sys.path.insert(0, str(Path(__file__).resolve().parent / 'support'))
from processes import start, stop, wait_for_text  # noqa: E402
from ros_watch import Watcher  # noqa: E402
from wall_map import wall_clouds  # noqa: E402

LATCHED = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


class GraphWatcher(Watcher):
    def __init__(self) -> None:
        super().__init__('skeleton_test')
        self.graphs: list[TopoGraph] = []
        self.bevs: list[BevImage] = []
        self.markers: list[MarkerArray] = []
        self.updates: list[MapUpdated] = []
        self.statuses: list[EpisodeStatus] = []
        self.node.create_subscription(TopoGraph, 'graph', self.graphs.append, LATCHED)
        self.node.create_subscription(BevImage, 'bev', self.bevs.append, LATCHED)
        self.node.create_subscription(MarkerArray, 'graph_markers', self.markers.append, LATCHED)
        self.node.create_subscription(MapUpdated, 'map_updated', self.updates.append, LATCHED)
        self.node.create_subscription(EpisodeStatus, 'episode_status', self.statuses.append, LATCHED)
        self.requests = self.node.create_publisher(DecisionRequest, 'decision_request', LATCHED)

    def ask(self, step: int, frames: int, robot) -> TopoGraph:
        episode = self.statuses[-1].episode_id if self.statuses else ''  # the skeleton answers the bridge's episode
        self.requests.publish(DecisionRequest(episode_id=episode, step_id=step, frames_required=frames,
                                              robot_pose=pose_msg(robot)))
        self.spin_until(lambda: any(g.step_id == step for g in self.graphs), timeout=240)
        return next(g for g in self.graphs if g.step_id == step)


@pytest.fixture
def ros():
    rclpy.init()
    watcher = GraphWatcher()
    yield watcher
    watcher.node.destroy_node()
    rclpy.try_shutdown()


def two_floor_path(scene) -> list:
    """Look around on the ground floor, climb the stairwell's flight, look around upstairs."""
    planner = VoxelPaths(scene.free_space, clearance=0.3)
    start = scene.start_pose.position
    upper = [r for r in scene.rooms if r.low[2] > 1.0]
    target = min(upper, key=lambda r: np.linalg.norm(r.centre[:2] - start[:2]))
    goal = np.array([*target.centre[:2], target.low[2] + CAMERA_HEIGHT])
    poses = look_around(start, entry=start + [1.0, 0, 0], radius=0.3, count=6, pitches=(0.3, -0.3))
    route = planner.path(poses[-1].position, goal)
    poses += with_headings(route, poses[-1].position)
    poses += look_around(goal, entry=route[-2], radius=0.3, count=6, pitches=(0.3, -0.3))
    return poses


@pytest.mark.slow
def test_a_two_storey_map_gives_a_graph_across_both_floors(tmp_path: Path, ros: GraphWatcher) -> None:
    scene = builtin_scene('two_storey', 0)
    reduced = str(package_share('asr_bringup') / 'config' / 'profiles' / 'reduced.yaml')  # nodes run by hand
    mapping = start(['mapping', '--ros-args', '-p', 'sensor_qos:=latched', '--params-file', reduced],
                    log=tmp_path / 'mapping.log')
    bridge = start(['sim_bridge', '--ros-args', '--params-file', reduced, '-p', 'scene:=two_storey',
                    '-p', 'wait_for_subscribers:=1'], log=tmp_path / 'bridge.log')
    skeleton = start(['skeleton', '--ros-args', '-p', 'map_timeout:=600.0', '-p', 'scoring_timeout:=600.0'],
                     log=tmp_path / 'skeleton.log')  # a slow CI machine
    try:
        wait_for_text(skeleton, 'Skeleton graphs', timeout=60)
        wait_for_text(mapping, 'Mapping at', timeout=60)
        path = two_floor_path(scene)
        publisher = ros.node.create_publisher(PathMsg, 'plan', LATCHED)
        ros.spin_until(lambda: publisher.get_subscription_count() > 0, timeout=30)
        msg = PathMsg()
        msg.header.frame_id = 'map'
        msg.poses = [PoseStamped(pose=pose_msg(p)) for p in path]
        publisher.publish(msg)
        ros.spin_until(lambda: ros.statuses and ros.statuses[-1].motions >= 1 and
                       ros.statuses[-1].motion == EpisodeStatus.MOTION_IDLE, timeout=120)
        status = ros.statuses[-1]
        assert status.last_outcome == EpisodeStatus.OUTCOME_REACHED, status.message
        # Asked from the middle of the flight, where the nearest ROIs (ActiveGS samples those first) lie on both floors.
        middle = min(path, key=lambda p: abs(p.position[2] - (path[0].position[2] + path[-1].position[2]) / 2))
        graph = ros.ask(1, status.frames_used, middle)
        assert not graph.partial, graph.status
        positions = np.array([[p.x, p.y, p.z] for p in graph.node_positions])
        floor_two = min(r.low[2] for r in scene.rooms if r.low[2] > 1.0)
        upstairs = positions[:, 2] > floor_two
        candidates = np.array(graph.candidate_nodes)
        # The robot's connected part of the graph spans both floors and holds candidates (free pockets
        # seen elsewhere, e.g. under furniture, are components of their own). From the middle of the
        # flight the candidates lie downstairs: upstairs, only one look-around has been mapped, and no
        # free voxel there keeps the candidates' clearance from unknown space yet.
        reach = np.zeros(len(positions), dtype=bool)
        reach[list(reachable(graph.robot_node, graph.edge_sources, graph.edge_targets))] = True
        assert (reach & upstairs).any() and (reach & ~upstairs).any()
        assert reach[candidates].any()
        assert len(graph.candidate_exploration) == len(graph.candidate_exploitation) == len(candidates)
        assert (len(graph.node_features) == 10 * len(positions) and
                0 <= min(graph.node_features) <= max(graph.node_features) <= 1)
        ros.spin_until(lambda: ros.bevs and ros.markers, timeout=30)
        bev = ros.bevs[-1]
        assert bev.step_id == 1 and len(bev.data) == len(bev.channels) * bev.height * bev.width
        assert ros.markers[-1].markers[0].action == Marker.DELETEALL  # stale markers go first
    finally:
        for process in (skeleton, bridge, mapping):
            assert stop(process) == 0, process.output()


def reachable(start: int, sources, targets) -> set[int]:
    neighbours: dict[int, list[int]] = {}
    for a, b in zip(sources, targets):
        neighbours.setdefault(a, []).append(b)
        neighbours.setdefault(b, []).append(a)
    reached, frontier = {start}, [start]
    while frontier:
        for n in neighbours.get(frontier.pop(), []):
            if n not in reached:
                reached.add(n)
                frontier.append(n)
    return reached


def publish_map(ros: GraphWatcher) -> None:
    """A small mapped wall, as the mapping node would publish it (no mapping node, so no scoring service)."""
    header = Header(frame_id='map')
    header.stamp.sec = 7
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    ros.keep = []
    for name, cloud in wall_clouds(header).items():
        ros.keep.append(ros.node.create_publisher(PointCloud2, name, latched))
        ros.keep[-1].publish(cloud)
    ros.keep.append(ros.node.create_publisher(MapUpdated, 'map_updated', latched))
    ros.keep[-1].publish(MapUpdated(header=header, frames_integrated=1))


def publish_pose(ros: GraphWatcher, robot) -> None:
    """The camera pose of the map's frame, as the bridge publishes it."""
    ros.keep.append(ros.node.create_publisher(PoseStamped, 'camera_pose', LATCHED))
    ros.keep[-1].publish(PoseStamped(header=Header(frame_id='map', stamp=Time(sec=7)), pose=pose_msg(robot)))


def test_missing_maps_and_scoring_give_partial_graphs_with_reasons(tmp_path: Path, ros: GraphWatcher) -> None:
    skeleton = start(['skeleton', '--ros-args', '-p', 'map_timeout:=2.0', '-p', 'scoring_timeout:=1.0'],
                     log=tmp_path / 'skeleton.log')
    robot = camera_pose(np.array([0.45, 0.15, 1.05]), yaw=0.0)
    try:
        wait_for_text(skeleton, 'Skeleton graphs', timeout=60)
        ros.spin_until(lambda: ros.requests.get_subscription_count() > 0, timeout=30)
        early = ros.ask(1, 1, robot)  # no map at all
        assert early.partial and 'the map holds 0 frames' in early.status and not early.node_positions
        publish_map(ros)
        unposed = ros.ask(2, 1, robot)  # a map, but not yet the camera pose of its frame
        assert unposed.partial and 'the trajectory holds 0 camera poses' in unposed.status
        publish_pose(ros, robot)
        down = ros.ask(3, 1, robot)  # a map, but no scoring service
        assert down.partial and 'score_viewpoints service is not up' in down.status and len(down.node_positions) > 1
        assert not down.candidate_nodes
        lost = ros.ask(4, 1, camera_pose(np.array([30.0, 30.0, 1.05]), yaw=0.0))  # outside the map
        assert lost.partial and 'robot pose is not connected' in lost.status

        def instant(request, response):  # scores every candidate as seeing nothing
            count = len(request.candidate_poses)
            response.visible_frontiers, response.roi_offsets = [0] * count, [0] * (count + 1)
            response.unexplored_share = response.confidence_sum = response.opacity_sum = [0.0] * count
            response.exploitation, response.image_pixels, response.success = [0.0] * count, 256, True
            return response

        def slow(request, response):
            time.sleep(2.0)  # longer than the node's scoring timeout
            response.success = False
            return response
        step = 5
        for service, wanted in ((instant, False), (slow, True)):  # a complete graph, then a partial one
            server = ros.node.create_service(ScoreViewpoints, 'score_viewpoints', service)
            for step in range(step, step + 16):  # until the node has discovered the service
                answer = ros.ask(step, 1, robot)
                if 'not up' not in answer.status:
                    break
            assert answer.partial == wanted, answer.status
            ros.node.destroy_service(server)
            step += 1
        assert 'no answer within 1 s' in answer.status
        assert skeleton.process.poll() is None
    finally:
        assert stop(skeleton) == 0, skeleton.output()
