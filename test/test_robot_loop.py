"""robot.launch.yaml over DDS, closed loop through the real robot's interface: driver-layout frames, odometry plus
mount instead of camera_pose, goals to a Nav2 stand-in, the episode status from Nav2's action status."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent / 'support'))
from bag_messages import decoded  # noqa: E402
from processes import SUPPORT, robot_environment, start, stop, wait_for_text  # noqa: E402

BUDGET = 6
DEPTH_DELAY_NS = 4_000_000
# The simulator in the Azure Kinect driver's layout; its own status, pose, goal and path topics moved
# aside, so that only the stand-in's forwarded goals move it and the policy hears only nav_monitor.
SIM_PARAMS = ['scene:=two_room', 'camera_profile:=azure_kinect', 'odom_child:=base_link', 'mode:=ground',
              'pitch_min:=0.0', 'pitch_max:=0.0',  # a wheeled base with config/robot.yaml's level mount
              f'depth_delay:={DEPTH_DELAY_NS / 1e9}', 'distortion_model:=rational_polynomial',
              'status_topic:=sim/episode_status', 'pose_topic:=sim/camera_pose', 'goal_topic:=sim/goal_pose',
              'path_topic:=sim/plan', 'frame_budget:=100', 'publish_points:=false', 'wait_for_subscribers:=2',
              'wait_for_odom_subscribers:=3']  # camera_pose, nav_monitor and the recorder
BRIDGE = ['sim_bridge', '--ros-args', *[word for p in SIM_PARAMS for word in ('-p', f'sim_bridge:{p}')]]


def stamp(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


@pytest.mark.slow
def test_a_closed_loop_episode_runs_through_the_robots_interface(tmp_path: Path) -> None:
    bridge = start(BRIDGE, log=tmp_path / 'bridge.log')
    standin = start([sys.executable, str(SUPPORT / 'nav2_standin.py')], log=tmp_path / 'nav2.log')
    wait_for_text(standin, 'nav2 stand-in ready')
    bag = tmp_path / 'robot'
    try:
        launch = subprocess.run(
            ['asr_launch', 'asr_bringup', 'robot.launch.yaml', 'profile:=reduced',
             '--param', f'nav_monitor:frame_budget:={BUDGET}', '--param', f'episode_recorder:output:={bag}',
             '--param', 'mapping:gaussians_every:=10'], capture_output=True, text=True, timeout=900,
            env=robot_environment())  # the robot's install: no simulator, experiments or open3d in the launch
    finally:
        stop(standin)
        stop(bridge)
    (tmp_path / 'launch.log').write_text(launch.stdout + launch.stderr)
    assert launch.returncode == 0, launch.stdout[-5000:] + launch.stderr[-3000:]
    drops = [line for line in (launch.stdout + launch.stderr).splitlines() if 'Dropped a' in line]
    got = decoded(bag)
    # the driver's layout: depth stamped apart from colour, rational_polynomial, odometry of base_link
    colour, depth = got['/rgb/image_raw'], got['/depth_to_rgb/image_raw']
    assert (colour[0].width, colour[0].height, colour[0].encoding) == (1280, 720, 'bgra8')
    assert [stamp(d) - stamp(c) for c, d in zip(colour, depth)] == [DEPTH_DELAY_NS] * len(colour)
    assert got['/rgb/camera_info'][0].distortion_model == 'rational_polynomial'
    assert got['/odom'][0].child_frame_id == 'base_link'
    # the mapping took keyframes of the pose node's camera poses, all paired despite the stamps
    updates = got['/map_updated']
    # (at least the budget: the base finishes its last motion while the launch stops, and its keyframes count)
    assert updates[-1].frames_integrated >= BUDGET
    assert updates[-1].frames_dropped == 0 and not drops, drops
    assert len(got['/camera_pose']) >= len(colour)
    # the robot launch's ground mode offered only poses a level camera on a base takes, 1.2 m up
    heights = {round(p.pose.position.z, 6) for p in got['/camera_pose']}
    assert heights == {1.2}
    # goals went to Nav2, and nav_monitor's status ended the episode at the keyframe budget
    status = got['/episode_status']
    done = next(s for s in status if s.done)
    assert done.frames_used == BUDGET and done.motions >= 1
    # stamped in the sensors' clock, which the mapping compares with its frames' to place the episode's start
    odom_stamps = [stamp(o) for o in got['/odom']]
    assert all(stamp(s) <= max(odom_stamps) for s in status) and stamp(done) >= min(odom_stamps)
    # each chosen view went to Nav2 as a base goal: yaw only, on the floor, in map; the stand-in drove the base there
    assert len(got['/goal']) == len(got['/base_goal']) == done.motions and got['/decision_record']
    for goal in got['/base_goal']:
        q = goal.pose.orientation
        assert goal.header.frame_id == 'map' and goal.pose.position.z == 0.0 and abs(q.x) < 1e-12 and abs(q.y) < 1e-12
    assert standin.output().count('base goal ') == done.motions
    assert 'frame budget of 6 frames is spent' in launch.stdout
    # each reached goal was over once its keyframe was in the map, so the policy saw every goal take a frame
    assert 'took no frame' not in launch.stdout
