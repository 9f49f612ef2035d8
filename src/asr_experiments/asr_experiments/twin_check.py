"""What a robot-twin episode's bag says of its goals: did the base get poses a base can take, and where did
the true camera stand after each motion Nav2 reported reached?

The twin records ``/ground_truth/camera_pose`` beside what a real robot records, so that the policy's
chosen views (``/goal``) can be held against where the camera really went. No rclpy: the bag's own
message definitions decode it.
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np

from asr_common.bag.reading import open_bag
from asr_common.geometry import rotation_angle
from asr_common.ros_convert import pose_from_msg, stamp_ns

Messages = dict[str, list[tuple[int, object]]]


class Arrival(NamedTuple):
    """How far the true camera stood from the chosen view when Nav2 reported motion ``motion`` reached."""

    motion: int
    metres: float
    radians: float


def bag_messages(bag: Path) -> Messages:
    """Every message of ``bag`` with its log time, per topic in log-time order."""
    with open_bag(bag) as reader:
        out: Messages = {}
        for connection, log_time, raw in reader.messages():
            out.setdefault(connection.topic, []).append((log_time, reader.deserialize(raw, connection.msgtype)))
        return out


def _gap(a, b) -> tuple[float, float]:
    """Metres and radians between two geometry_msgs/Pose."""
    a, b = pose_from_msg(a), pose_from_msg(b)
    return float(np.linalg.norm(a.position - b.position)), rotation_angle(a.rotation, b.rotation)


def base_goal_problems(messages: Messages, *, map_frame: str = 'map') -> list[str]:
    """Why any goal on ``/base_goal`` is no pose a wheeled base takes (not in the map frame, off the floor,
    rolled or pitched); [] when all are."""
    problems = []
    for number, (_, goal) in enumerate(messages.get('/base_goal', []), start=1):
        q = goal.pose.orientation
        if goal.header.frame_id != map_frame:
            problems.append(f"base goal {number} is in '{goal.header.frame_id}', not '{map_frame}'")
        if goal.pose.position.z != 0.0:
            problems.append(f'base goal {number} is {goal.pose.position.z} m off the floor')
        if abs(q.x) > 1e-12 or abs(q.y) > 1e-12:
            problems.append(f'base goal {number} rolls or pitches (quaternion x {q.x}, y {q.y})')
    return problems


def reached_motions(messages: Messages) -> dict[int, int]:
    """Each motion the episode status reported reached, with the stamp of the status that ended it."""
    ended: dict[int, int] = {}
    for _, status in messages.get('/episode_status', []):
        if (status.motion == status.MOTION_IDLE and status.last_outcome == status.OUTCOME_REACHED
                and status.motions > 0):
            ended.setdefault(status.motions, stamp_ns(status.header))
    return ended


def arrivals(messages: Messages) -> list[Arrival]:
    """For each reached motion, the last true camera pose stamped by the status that ended it (the status
    carries the newest odometry's stamp, the sensors' clock) against the view the policy chose."""
    goals = [goal for _, goal in messages.get('/goal', [])]
    truths = sorted(((stamp_ns(p.header), p.pose) for _, p in messages.get('/ground_truth/camera_pose', [])),
                    key=lambda t: t[0])
    out = []
    for motion, ended in sorted(reached_motions(messages).items()):
        before = [pose for at, pose in truths if at <= ended]
        if motion > len(goals) or not before:
            continue
        out.append(Arrival(motion, *_gap(before[-1], goals[motion - 1].pose)))
    return out


class PoseErrors(NamedTuple):
    """How far the camera poses composed from TF lay from the truth at their frames' stamps: mean and worst."""

    count: int
    mean_m: float
    max_m: float
    mean_rad: float
    max_rad: float


def tf_pose_errors(messages: Messages) -> PoseErrors:
    """Each ``/camera_pose`` against ``/ground_truth/camera_pose`` of the same stamp (those with one)."""
    truth = {stamp_ns(p.header): p.pose for _, p in messages.get('/ground_truth/camera_pose', [])}
    gaps = np.array([_gap(p.pose, truth[stamp_ns(p.header)]) for _, p in messages.get('/camera_pose', [])
                     if stamp_ns(p.header) in truth]).reshape(-1, 2)
    if not len(gaps):
        return PoseErrors(0, 0.0, 0.0, 0.0, 0.0)
    metres, radians = gaps[:, 0], gaps[:, 1]
    return PoseErrors(len(gaps), float(metres.mean()), float(metres.max()), float(radians.mean()),
                      float(radians.max()))
