"""The simulated bridge over real DDS: a recorded scripted tour, and bad goals that leave it running."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
from asr_msgs.msg import EpisodeStatus
from asr_msgs.srv import GetFrameBudget, ResetEpisode
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path as PathMsg
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosbags.highlevel import AnyReader

from asr_common.geometry import rotation_angle
from asr_sim_bridge.sim.builtin_scenes import builtin_scene
from asr_sim_bridge.sim.robot import SIM_MOTION
from asr_sim_bridge.sim.tour import tour_frames

sys.path.insert(0, str(Path(__file__).resolve().parent / 'support'))
from processes import start, stop, wait_for_text  # noqa: E402

SIZE = 96


@pytest.mark.slow
def test_recorded_tour_has_every_frame_in_order_on_the_path(tmp_path: Path) -> None:
    bag = tmp_path / 'tour'
    result = subprocess.run(
        ['asr_launch', 'asr_bringup', 'tour.launch.yaml', '--param', f'episode_recorder:output:={bag}',
         '--param', 'sim_bridge:scene:=two_room',
         '--param', f'sim_bridge:width:={SIZE}', '--param', f'sim_bridge:height:={SIZE}',
         '--param', f'scripted_tour:map_directory:={tmp_path / "tour_map"}', '--param', 'mapping:iterations:=1'],
        capture_output=True, text=True, timeout=600, check=False,
    )
    assert result.returncode == 0, result.stdout[-3000:]
    scene = builtin_scene('two_room', 0)
    poses = tour_frames(scene)
    expected = [pose.position for pose in poses]
    frames = len(expected)

    topics: dict[str, list] = {}
    with AnyReader([bag]) as reader:
        for connection, _, raw in reader.messages():
            topics.setdefault(connection.topic, []).append(reader.deserialize(raw, connection.msgtype))
    for name in ('/rgb/image_raw', '/depth_to_rgb/image_raw', '/rgb/camera_info', '/depth_to_rgb/camera_info',
                 '/points2', '/camera_pose', '/odom', '/clock'):
        assert len(topics[name]) == frames, name
    for colour, depth, info, cloud in zip(topics['/rgb/image_raw'], topics['/depth_to_rgb/image_raw'],
                                          topics['/rgb/camera_info'], topics['/points2']):
        assert (colour.encoding, colour.width, colour.height, colour.step) == ('rgb8', SIZE, SIZE, 3 * SIZE)
        assert (depth.encoding, depth.width, depth.height, depth.step) == ('16UC1', SIZE, SIZE, 2 * SIZE)
        assert (info.width, info.height) == (SIZE, SIZE) and info.k[0] == pytest.approx(SIZE / 2 / np.tan(np.pi / 6))
        assert (cloud.width, cloud.height, cloud.point_step) == (SIZE, SIZE, 32)
        assert colour.header.stamp == depth.header.stamp == info.header.stamp == cloud.header.stamp
        assert colour.header.frame_id == 'rgb_camera_link'
    stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in topics['/rgb/image_raw']]
    assert all(a < b for a, b in zip(stamps, stamps[1:]))
    moves = np.linalg.norm(np.diff(np.array(expected), axis=0), axis=1)
    assert np.all(moves <= 0.3 + 1e-9)  # 0.3 m steps along the path (shorter at its corners and end)
    # Sim time at 1 m/s along the path: a step that passes a waypoint goes through it, not along the chord; a step
    # that turns further than it moves takes the turn's time
    turns = np.array([rotation_angle(a.rotation, b.rotation) for a, b in zip(poses, poses[1:])]) / SIM_MOTION.turn_rate
    gaps = np.diff(stamps) / 1e9
    assert np.all(gaps >= moves - 1e-6) and np.all(gaps <= np.maximum(0.3, turns) + 1e-6)
    positions = np.array([[m.pose.position.x, m.pose.position.y, m.pose.position.z] for m in topics['/camera_pose']])
    assert np.allclose(positions, np.array(expected), atol=1e-9)
    assert len(topics['/plan']) == 1  # the tour waited for the recorder before sending it
    status = topics['/episode_status'][-1]
    assert status.frames_used == frames and status.last_outcome == EpisodeStatus.OUTCOME_REACHED
    assert moves.sum() - 1e-9 <= status.path_length <= (stamps[-1] - stamps[0]) / 1e9 + 1e-6  # turns take time too
    # The mapping node took every frame before the tour had it save the map beside the bag.
    assert topics['/map_updated'][-1].frames_integrated == frames and topics['/map_updated'][-1].frames_dropped == 0
    assert len(topics['/gaussians']) >= 2 and topics['/gaussians'][-1].width == topics['/map_updated'][-1].num_gaussians
    metrics = subprocess.run(['asr_map_metrics', str(tmp_path / 'tour_map' / 'map.ply'), '--bag', str(bag),
                              '--views', '10',
                              '--json', str(tmp_path / 'metrics.json')], capture_output=True, text=True, timeout=300)
    assert metrics.returncode == 0, metrics.stderr
    result = json.loads((tmp_path / 'metrics.json').read_text())
    assert (result['scene'], result['seed'], result['gaussians']) == \
        ('two_room', 0, topics['/map_updated'][-1].num_gaussians)
    mapped, blank = result['metrics'], result['blank']
    assert mapped['psnr'] > blank['psnr'] + 5 and mapped['completeness'] > 0.3 and mapped['lpips'] is None
    assert 'LPIPS not computed (no weights given)' in metrics.stdout
    assert (tmp_path / 'tour_map' / 'voxels.npz').exists()
    # The tour asked for a skeleton graph at its end (24 frames) and waited for it.
    assert [r.frames_required for r in topics['/decision_request']] == [frames]
    graph = topics['/graph'][-1]
    assert graph.step_id == frames and not graph.partial, graph.status
    assert len(graph.candidate_nodes) > 0 and len(topics['/bev']) == 1 and len(topics['/graph_markers']) == 1


class Driver:
    """A test-side node that sends goals to the bridge and watches its status."""

    def __init__(self) -> None:
        self.node = rclpy.create_node('bridge_test_driver')
        latched = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.statuses: list[EpisodeStatus] = []
        self.node.create_subscription(EpisodeStatus, 'episode_status', self.statuses.append, latched)
        self.goal = self.node.create_publisher(PoseStamped, 'goal_pose', 10)
        self.path = self.node.create_publisher(PathMsg, 'plan', 10)
        self.reset = self.node.create_client(ResetEpisode, 'reset_episode')
        self.budget = self.node.create_client(GetFrameBudget, 'get_frame_budget')

    def spin_until(self, predicate, timeout: float = 30.0) -> None:
        deadline = time.monotonic() + timeout
        while not predicate():
            assert time.monotonic() < deadline, 'timed out'
            rclpy.spin_once(self.node, timeout_sec=0.05)

    def send(self, publisher, msg) -> EpisodeStatus:
        """Publish and wait for the status that answers this motion."""
        self.spin_until(lambda: publisher.get_subscription_count() > 0)
        motions = self.statuses[-1].motions if self.statuses else 0
        publisher.publish(msg)
        self.spin_until(lambda: self.statuses and self.statuses[-1].motions > motions
                        and self.statuses[-1].motion == EpisodeStatus.MOTION_IDLE)
        return self.statuses[-1]

    def call(self, client, request):
        assert client.wait_for_service(timeout_sec=30)
        future = client.call_async(request)
        self.spin_until(future.done)
        return future.result()


def goal(x: float, y: float, z: float, w: float = 1.0) -> PoseStamped:
    msg = PoseStamped()
    msg.header.frame_id = 'map'
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = x, y, z
    msg.pose.orientation.w = w
    return msg


@pytest.fixture
def bridge(tmp_path: Path):
    running = start(['sim_bridge', '--ros-args', '-p', 'scene:=two_room', '-p', 'width:=64', '-p', 'height:=64'],
                    log=tmp_path / 'bridge.log')
    wait_for_text(running, "Scene 'two_room'", timeout=60)
    rclpy.init()
    driver = Driver()
    yield running, driver
    driver.node.destroy_node()
    rclpy.try_shutdown()
    assert stop(running) == 0, running.output()


def test_bad_goals_are_rejected_and_the_bridge_keeps_running(bridge) -> None:
    running, driver = bridge
    driver.spin_until(lambda: driver.statuses)
    scene = builtin_scene('two_room', 0)
    room = scene.rooms[0]
    inside_wall = (scene.rooms[0].high[0] + scene.rooms[1].low[0]) / 2
    cases = {
        'NaN or infinite': goal(float('nan'), 1.0, 1.2),
        'outside the scene bounds': goal(50.0, 1.0, 1.2),
        'inside an obstacle': goal(inside_wall, room.low[1] + 0.2, 1.2),
        'not a valid quaternion': goal(*room.centre[:2], 1.2, w=0.0),
    }
    for phrase, msg in cases.items():
        status = driver.send(driver.goal, msg)
        assert status.last_outcome == EpisodeStatus.OUTCOME_REJECTED and phrase in status.message, status.message
        assert 'Rejected goal: ' in running.output()
    empty = driver.send(driver.path, PathMsg())
    assert empty.last_outcome == EpisodeStatus.OUTCOME_REJECTED and 'the path is empty' in empty.message
    assert empty.frames_used == 1  # nothing moved, no frame spent
    reached = driver.send(driver.goal, goal(room.centre[0], room.centre[1], 1.2))
    assert reached.last_outcome == EpisodeStatus.OUTCOME_REACHED, reached.message
    budget = driver.call(driver.budget, GetFrameBudget.Request())
    assert budget.frames_used == reached.frames_used and budget.frames_left == 200 - reached.frames_used
    assert running.process.poll() is None


def test_reset_with_an_unreadable_mesh_is_refused_and_a_valid_reset_works(bridge, tmp_path: Path) -> None:
    running, driver = bridge
    broken = tmp_path / 'broken.ply'
    broken.write_text('this is not a ply file\n')
    refused = driver.call(driver.reset, ResetEpisode.Request(scene=str(broken), seed=0))
    assert not refused.success and 'broken.ply' in refused.message
    unsupported = driver.call(driver.reset, ResetEpisode.Request(scene=str(tmp_path / 'scene.stl'), seed=0))
    assert not unsupported.success
    budget = driver.call(driver.budget, GetFrameBudget.Request())
    assert budget.frames_used == 1  # the refused resets left the running episode alone
    blocked_start = ResetEpisode.Request(scene='apartment', seed=1, use_start_pose=True)
    blocked_start.start_pose.position.x = 500.0
    blocked_start.start_pose.orientation.w = 1.0
    refused_start = driver.call(driver.reset, blocked_start)
    assert not refused_start.success and 'start pose refused' in refused_start.message
    assert driver.statuses[-1].scene == 'two_room'
    reset = driver.call(driver.reset, ResetEpisode.Request(episode_id='second', scene='two_room', seed=3))
    assert reset.success and reset.status.episode_id == 'second' and reset.status.frames_used == 1
    driver.spin_until(lambda: driver.statuses and driver.statuses[-1].episode_id == 'second')
    assert running.process.poll() is None


@pytest.mark.parametrize(('params', 'phrase'), [
    (['scene:={folder}/missing.obj'], 'missing.obj'),
    (['bounds:=[0.0, 1.0]'], 'bounds must be 6 finite numbers'),
    (['start_position:=[a, b, c]'], 'start_position must be 3 finite numbers'),
    (['free_space_resolution:=-0.1'], 'free_space_resolution must be a positive number'),
    (['up_axis:=w'], "up_axis 'w' is not one of"),
])
def test_unreadable_mesh_or_bad_mesh_options_at_start_are_one_sentence(tmp_path: Path, params: list[str],
                                                                        phrase: str) -> None:
    words = [word for param in params for word in ('-p', param.format(folder=tmp_path))]
    result = subprocess.run(['sim_bridge', '--ros-args', *words], capture_output=True, text=True, timeout=60,
                            check=False)
    text = result.stdout + result.stderr
    assert result.returncode == 2 and 'Traceback' not in text
    fatal = [line for line in text.splitlines() if '[FATAL]' in line]
    assert len(fatal) == 1 and phrase in fatal[0]


def test_the_bridge_steps_only_while_it_has_frames_to_send() -> None:
    """Its timer stops once the robot stands, so that an idle bridge leaves the CPU to the mapping; a goal and a
    reset start it again, and the motion's frames all come."""
    from asr_sim_bridge.sim_bridge_node import SimBridge  # noqa: PLC0415 - needs rclpy initialised with its args

    rclpy.init(args=['--ros-args', '-p', 'scene:=two_room', '-p', 'width:=32', '-p', 'height:=32',
                     '-p', 'publish_points:=false'])
    try:
        bridge, driver = SimBridge(), Driver()
        executor = rclpy.executors.SingleThreadedExecutor()
        executor.add_node(bridge)
        executor.add_node(driver.node)

        def spin_until(predicate) -> None:
            deadline = time.monotonic() + 60
            while not predicate():
                assert time.monotonic() < deadline, 'timed out'
                executor.spin_once(timeout_sec=0.05)

        spin_until(lambda: driver.statuses and bridge._timer.is_canceled())
        assert driver.statuses[-1].frames_used == 1  # the first frame, then nothing to do
        room = builtin_scene('two_room', 0).rooms[0]
        spin_until(lambda: driver.goal.get_subscription_count() > 0)
        driver.goal.publish(goal(room.centre[0], room.centre[1], 1.2))
        spin_until(lambda: driver.statuses[-1].last_outcome == EpisodeStatus.OUTCOME_REACHED
                   and bridge._timer.is_canceled())
        reached = driver.statuses[-1]
        assert reached.frames_used > 2 and reached.motion == EpisodeStatus.MOTION_IDLE
        future = driver.reset.call_async(ResetEpisode.Request(scene='two_room', seed=1))
        spin_until(future.done)
        assert future.result().success
        episode = future.result().status.episode_id
        # Only the timer sends a first frame: the new episode's comes, and the timer stops again.
        spin_until(lambda: driver.statuses[-1].episode_id == episode and driver.statuses[-1].frames_used == 1
                   and bridge._timer.is_canceled())
    finally:
        rclpy.try_shutdown()


def test_the_twin_steps_only_while_the_base_drives_and_a_standing_base_keeps_its_odometry() -> None:
    """The twin's step timer stops once its first frame is out and the base stands; its standing odometry still
    goes out (nav_monitor judges the base at rest by it)."""
    from nav_msgs.msg import Odometry  # noqa: PLC0415

    from asr_sim_bridge.robot_twin_node import RobotTwin  # noqa: PLC0415 - needs rclpy initialised with its args

    rclpy.init(args=['--ros-args', '-p', 'scene:=two_room', '-p', 'publish_points:=false'])
    try:
        twin, listener = RobotTwin(), rclpy.create_node('twin_test_listener')
        odometry: list[Odometry] = []
        listener.create_subscription(Odometry, 'odom', odometry.append, 100)
        executor = rclpy.executors.SingleThreadedExecutor()
        executor.add_node(twin)
        executor.add_node(listener)
        deadline = time.monotonic() + 60
        while not (twin._timer.is_canceled() and len(odometry) >= 5):
            assert time.monotonic() < deadline, 'timed out'
            executor.spin_once(timeout_sec=0.05)
        stamps = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in odometry]
        assert all(a < b for a, b in zip(stamps, stamps[1:]))  # the standing base's clock moves on
        assert twin._timer.is_canceled()
    finally:
        rclpy.try_shutdown()
