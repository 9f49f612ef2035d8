"""The mapping node over real DDS: frames from the bridge become a map that beats a blank one;
bad frames are dropped."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
import rclpy
from asr_msgs.msg import MapUpdated
from asr_msgs.srv import SaveMap, ScoreViewpoints
from geometry_msgs.msg import PoseStamped
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CameraInfo, Image

from asr_common.geometry import camera_pose, quaternion_xyzw
from asr_common.ros_convert import pose_msg
from asr_experiments.novel_views import blank_surfels, evaluate_maps
from asr_mapping.ply import read_ply
from asr_sim_bridge.sim.builtin_scenes import builtin_scene
from asr_sim_bridge.sim.episode import SimRobot
from asr_sim_bridge.sim.robot import SIM_MOTION, CollisionChecker, Mode, slerp_yaw_pitch

sys.path.insert(0, str(Path(__file__).resolve().parent / 'support'))
from processes import start, stop, wait_for_text  # noqa: E402
from ros_watch import Watcher  # noqa: E402

LATCHED = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


class MapWatcher(Watcher):
    def __init__(self) -> None:
        super().__init__('mapping_test')
        self.updates: list[MapUpdated] = []
        self.node.create_subscription(MapUpdated, 'map_updated', self.updates.append, LATCHED)


@pytest.fixture
def ros():
    rclpy.init()
    watcher = MapWatcher()
    yield watcher
    watcher.node.destroy_node()
    rclpy.try_shutdown()


@pytest.mark.slow
def test_bridge_frames_map_far_better_than_a_blank_map(tmp_path: Path, ros: MapWatcher) -> None:
    mapping = start(['mapping', '--ros-args', '-p', 'sensor_qos:=latched', '-p', 'iterations:=2'],
                   log=tmp_path / 'mapping.log')
    bridge = start(['sim_bridge', '--ros-args', '-p', 'scene:=two_room', '-p', 'width:=96', '-p', 'height:=96',
                    '-p', 'publish_points:=false', '-p', 'wait_for_subscribers:=1'], log=tmp_path / 'bridge.log')
    try:
        wait_for_text(mapping, 'Mapping at', timeout=60)
        ros.spin_until(lambda: ros.updates and ros.updates[-1].frames_integrated >= 1)
        scene = builtin_scene('two_room', 0)
        goal = PoseStamped()
        target = scene.start_pose.position + np.array([-1.2, 0.0, 0.0])
        goal.pose.position.x, goal.pose.position.y, goal.pose.position.z = (float(v) for v in target)
        turned = camera_pose(target, yaw=np.pi)  # goal orientations are camera (optical) orientations
        goal.pose.orientation.x, goal.pose.orientation.y, goal.pose.orientation.z, goal.pose.orientation.w = (
            float(v) for v in quaternion_xyzw(turned.rotation))
        publisher = ros.node.create_publisher(PoseStamped, 'goal_pose', 10)
        ros.spin_until(lambda: publisher.get_subscription_count() > 0, timeout=30)
        publisher.publish(goal)
        ros.spin_until(lambda: ros.updates[-1].frames_integrated >= 5, timeout=240)
        assert ros.updates[-1].frames_dropped == 0
        saved = ros.call(ros.node.create_client(SaveMap, 'save_map'), SaveMap.Request(directory=str(tmp_path / 'map')))
        assert saved.success, saved.message
        surfels = read_ply(tmp_path / 'map' / 'map.ply')
        # Views halfway between the frames the bridge took (its own stepping, computed here again).
        robot = SimRobot(CollisionChecker(scene), profile=SIM_MOTION, mode=Mode.FREE_FLYING)
        taken = [scene.start_pose] + robot.plan([turned]).poses
        views = [camera_pose((a.position + b.position) / 2, yaw=slerp_yaw_pitch(a, b, 0.5)[0])
                 for a, b in zip(taken[:-1], taken[1:])]
        check_scoring(ros, frames=ros.updates[-1].frames_integrated, seen=turned,
                      unseen=camera_pose(turned.position, yaw=0.0, pitch=-1.2))  # back at the start, up at the ceiling
        mapped, blank = evaluate_maps({'map': surfels, 'blank': blank_surfels()}, scene, views, width=64, height=64,
                                      surface_points=20_000).values()
        assert mapped.psnr > blank.psnr + 5 and mapped.depth_mae < 0.5 * blank.depth_mae
        assert mapped.completeness > blank.completeness and mapped.accuracy > 0.8
    finally:
        assert stop(bridge) == 0, bridge.output()
        assert stop(mapping) == 0, mapping.output()


def check_scoring(ros: MapWatcher, *, frames: int, seen, unseen) -> None:
    client = ros.node.create_client(ScoreViewpoints, 'score_viewpoints')
    request = ScoreViewpoints.Request(candidate_poses=[pose_msg(seen), pose_msg(unseen)], frames_required=frames)
    scores = ros.call(client, request)
    assert scores.success, scores.message
    assert len(scores.visible_frontiers) == len(scores.opacity_sum) == len(scores.exploitation) == 2
    assert len(scores.roi_offsets) == 3 and scores.roi_offsets[-1] == len(scores.roi_ids)
    # The mapped view renders the map; the unseen one looks at unknown space and sees frontiers.
    assert scores.opacity_sum[0] > 2 * scores.opacity_sum[1]
    assert scores.unexplored_share[1] > scores.unexplored_share[0]
    assert scores.visible_frontiers[1] > 0 and scores.scoring_time > 0
    assert scores.image_pixels == 32 * 32 and max(scores.opacity_sum) <= scores.image_pixels
    early = ros.call(client, ScoreViewpoints.Request(candidate_poses=[pose_msg(seen)], frames_required=frames + 100))
    assert not early.success and f'{frames + 100} required' in early.message
    broken = pose_msg(seen)
    broken.position.x = float('nan')
    refused = ros.call(client, ScoreViewpoints.Request(candidate_poses=[broken]))
    assert not refused.success and 'invalid' in refused.message


@pytest.mark.slow
def test_bad_frames_are_dropped_with_a_reason_and_the_node_keeps_running(tmp_path: Path, ros: MapWatcher) -> None:
    mapping = start(['mapping', '--ros-args', '-p', 'sensor_qos:=latched', '-p', 'sync_timeout:=1.0'],
                   log=tmp_path / 'mapping.log')
    try:
        wait_for_text(mapping, 'Mapping at', timeout=60)
        colour = ros.node.create_publisher(Image, 'rgb/image_raw', LATCHED)
        depth = ros.node.create_publisher(Image, 'depth_to_rgb/image_raw', LATCHED)
        info = ros.node.create_publisher(CameraInfo, 'rgb/camera_info', LATCHED)
        pose = ros.node.create_publisher(PoseStamped, 'camera_pose', LATCHED)
        ros.spin_until(lambda: min(p.get_subscription_count() for p in (colour, depth, info, pose)) > 0, timeout=30)

        def send(sec: int, *, depth_value=2.0, encoding='16UC1', depth_size=16, pose_sec=None, with_info=True):
            stamp = {'sec': sec, 'nanosec': 0}
            if with_info:
                msg = CameraInfo(width=16, height=16)
                msg.k = [10.0, 0, 7.5, 0, 10.0, 7.5, 0, 0, 1]
                msg.header.stamp.sec = sec
                info.publish(msg)
            p = PoseStamped()
            p.header.stamp.sec = sec if pose_sec is None else pose_sec
            p.pose.orientation.w = 1.0
            pose.publish(p)
            c = Image(encoding='rgb8', width=16, height=16, step=48, data=bytes(16 * 16 * 3))
            c.header.stamp.sec, c.header.stamp.nanosec = stamp['sec'], 0
            values = np.full((depth_size, depth_size), depth_value, np.float32)
            raw = (values * 1000).astype('<u2') if encoding == '16UC1' else values
            d = Image(encoding=encoding, width=depth_size, height=depth_size, step=depth_size * raw.itemsize,
                      data=raw.tobytes())
            d.header.stamp.sec = sec
            colour.publish(c)
            depth.publish(d)

        cases = [
            (dict(sec=9, with_info=False), 'no camera info has arrived within 1 s'),  # waited for, then dropped
            (dict(sec=10, depth_value=float('nan'), encoding='32FC1'), 'no valid pixel'),
            (dict(sec=11, depth_value=float('inf'), encoding='32FC1'), 'no valid pixel'),
            (dict(sec=12, depth_value=0.0), 'no valid pixel'),
            (dict(sec=13, depth_size=8), 'but depth is'),
            (dict(sec=14, encoding='mono16'), "depth encoding 'mono16'"),
            (dict(sec=15, pose_sec=5), 'away from the frame'),  # decided by the next frame's pose or the timeout
        ]
        for number, (kwargs, phrase) in enumerate(cases, start=1):
            send(**kwargs)
            if kwargs['sec'] != 15:
                wait_for_text(mapping, phrase, timeout=30)
                # map_updated counts each drop at once: a waiter on a frame count is not kept waiting
                ros.spin_until(lambda n=number: ros.updates and ros.updates[-1].frames_dropped == n, timeout=30)
                assert ros.updates[-1].frames_integrated == 0
        send(sec=20)  # a good frame after all of them
        wait_for_text(mapping, 's away from the frame', timeout=30)
        ros.spin_until(lambda: ros.updates and ros.updates[-1].frames_integrated == 1, timeout=60)
        assert ros.updates[-1].frames_dropped == len(cases), mapping.output()
        assert mapping.process.poll() is None
    finally:
        assert stop(mapping) == 0, mapping.output()
