"""robot.launch.yaml's nodes over DDS against the robot twin (robot_twin.launch.yaml), closed loop: distorted driver
frames, TF with a drifting map -> odom, base goals through Nav2's action, and Nav2's failures."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest
from geometry_msgs.msg import Pose

from asr_common.geometry import rotation_angle
from asr_common.ros_convert import pose_from_msg, stamp_ns
from asr_experiments.twin_check import arrivals, bag_messages, base_goal_problems, tf_pose_errors

BUDGET = 7


def run_twin(tmp_path: Path, *twin: str, monitor: tuple[str, ...] = (),
             budget: int = BUDGET) -> tuple[subprocess.CompletedProcess, dict]:
    bag = tmp_path / 'robot'
    args = ['asr_launch', 'asr_bringup', 'robot_twin.launch.yaml', 'profile:=reduced', 'seed:=1000001',
            '--param', f'nav_monitor:frame_budget:={budget}', '--param', f'episode_recorder:output:={bag}',
            '--param', 'mapping:gaussians_every:=10', '--param', 'robot_twin:real_time_factor:=0.0',
            # Nav2's planner refuses the skeleton's views above furniture (no base stands under a table), several in
            # a row at times, besides the failures a test injects: the episode must not end as stalled
            '--param', 'policy:max_stalled:=20',
            *[word for p in twin for word in ('--param', f'robot_twin:{p}')],
            *[word for p in monitor for word in ('--param', f'nav_monitor:{p}')]]
    launch = subprocess.run(args, capture_output=True, text=True, timeout=900)
    (tmp_path / 'launch.log').write_text(launch.stdout + launch.stderr)
    assert launch.returncode == 0, launch.stdout[-5000:] + launch.stderr[-3000:]
    return launch, bag_messages(bag)


def dropped_once_under_way(output: str) -> list[str]:
    """The drops logged from the first goal to Nav2 to the end of the episode. Before it, a camera streams while
    the nodes still find each other (a volatile /tf subscription that has not matched yet places no frame), as on
    a robot; after it, the base finishes its last motion while the nodes stop, and those frames count for nothing."""
    lines = output.splitlines()
    start = next(k for k, line in enumerate(lines) if 'goal 1 sent to Nav2' in line)
    end = next(k for k, line in enumerate(lines) if 'Episode over' in line)
    return [line for line in lines[start:end] if 'Dropped a' in line or 'Dropped the frame' in line]


def done_status(got: dict):
    done = [s for _, s in got['/episode_status'] if s.done]
    assert done, f"the episode did not end: {got['/episode_status'][-1][1].message}"
    return done[0]


@pytest.mark.slow
def test_on_the_twin_base_goals_put_the_camera_on_the_chosen_views_and_tf_places_every_frame(tmp_path: Path) -> None:
    launch, got = run_twin(tmp_path, budget=10)  # a long motion or a turn can take 4 keyframes: room for 3 motions
    output = launch.stdout + launch.stderr
    assert dropped_once_under_way(output) == []
    done = done_status(got)
    assert done.frames_used == 10 and 'frame budget of 10 frames is spent' in launch.stdout
    # the driver's frames, through its lens; the robot's frame tree, with a drifting map -> odom
    info = got['/rgb/camera_info'][0][1]
    assert info.distortion_model == 'rational_polynomial' and any(info.d)
    assert {(t.header.frame_id, t.child_frame_id) for _, m in got['/tf_static'] for t in m.transforms} == {
        ('base_link', 'camera_base'), ('camera_base', 'depth_camera_link'), ('depth_camera_link', 'rgb_camera_link')}
    map_odom = [t for _, m in got['/tf'] for t in m.transforms if t.child_frame_id == 'odom']
    assert rotation_angle(pose_from_msg(_pose_of(map_odom[0])).rotation,
                          pose_from_msg(_pose_of(map_odom[-1])).rotation) > 0.002
    assert {o.header.frame_id for _, o in got['/odom']} == {'odom'}
    # every camera pose the mapping took came from TF at its frame's stamp: the truth, drift and all
    # (the recorder stops while the base ends its last motion: a last frame's truth may miss the bag)
    errors, recorded = tf_pose_errors(got), truth_recorded(got)
    assert errors.count == len(recorded) >= done.frames_used  # each at the stamp of a true pose
    # a frame where the simulated base changes its turn within an odometry period is off by up to a few hundredths of
    # a radian: the base turns at a constant rate per step, which interpolation between 10 Hz samples cannot follow
    assert errors.max_m < 0.03 and errors.max_rad < 0.05 and errors.mean_rad < 0.005, errors
    # every goal the base got is a base pose in map, and Nav2 (the twin) planned each reached one
    goals, base_goals = got['/goal'], got['/base_goal']
    assert len(goals) == len(base_goals) == done.motions and got['/plan'] and got['/view_plan']
    assert base_goal_problems(got) == []
    # after each motion Nav2 reported reached, the true camera stands on the view the policy chose
    reached = arrivals(got)
    assert len(reached) >= 3
    assert all(a.metres < 0.05 and a.radians < 0.05 for a in reached), reached


def truth_recorded(got: dict) -> list:
    """The camera poses stamped no later than the last true pose the bag holds."""
    last = max(stamp_ns(p.header) for _, p in got['/ground_truth/camera_pose'])
    return [p for _, p in got['/camera_pose'] if stamp_ns(p.header) <= last]


def _pose_of(transform_stamped) -> Pose:
    pose = Pose()
    t = transform_stamped.transform.translation
    pose.position.x, pose.position.y, pose.position.z = t.x, t.y, t.z
    pose.orientation = transform_stamped.transform.rotation
    return pose


@pytest.mark.slow
def test_on_the_twin_the_episode_goes_on_through_nav2s_failures_slow_odometry_and_late_tf(tmp_path: Path) -> None:
    launch, got = run_twin(tmp_path, 'drift:=false', 'odom_rate:=5.0', 'tf_lag:=0.2', 'reject_goals:=[2]',
                           'abort_goals:=[3]', 'stall_goals:=[4]', monitor=('stuck_timeout:=3.0',))
    output = launch.stdout + launch.stderr
    assert dropped_once_under_way(output) == []  # TF came late, within tf_wait
    done = done_status(got)
    assert done.frames_used == BUDGET and done.motions >= 5
    messages = [s.message for _, s in got['/episode_status']]
    assert any('goal 2 rejected by Nav2' in m for m in messages)
    assert any('aborted by Nav2 (error 105: the controller failed' in m for m in messages)
    assert any('stuck' in m for m in messages)
    assert 'Goal 4 canceled' in output or 'Goal 4 preempted' in output  # the stalled goal gave way to the next
    # the base's odometry at 5 Hz of sim time, also while it stands
    gaps = np.diff(sorted({stamp_ns(o.header) for _, o in got['/odom']}))
    assert np.median(gaps) == pytest.approx(200_000_000, abs=1_000)
    map_odom = {(t.transform.translation.x, t.transform.rotation.z) for _, m in got['/tf'] for t in m.transforms
                if t.child_frame_id == 'odom'}
    assert map_odom == {(0.0, 0.0)}  # no drift
