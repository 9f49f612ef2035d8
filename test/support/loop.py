"""Shared by the closed-loop tests: the reduced CPU setting and reading an episode bag."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from rosbags.highlevel import AnyReader

# The reduced CPU setting of the loop tests: 64x64 frames, one optimisation step per frame, 16x16 scoring.
SMALL = ['sim_bridge:scene:=two_room', 'sim_bridge:width:=64', 'sim_bridge:height:=64',
         'sim_bridge:publish_points:=false', 'mapping:iterations:=1', 'mapping:scoring_width:=16',
         'mapping:scoring_height:=16']

# A node graph on a loaded 2-core machine can wait long for its map or its scores: the
# skeleton's timeouts are for dead services, not slow ones.
PATIENT = ['skeleton:map_timeout:=600.0', 'skeleton:scoring_timeout:=600.0',
           'policy:graph_timeout:=1500.0']  # and the policy asks again only after both


def read_bag(bag: Path) -> dict[str, list]:
    """Every message of a bag by topic, deserialised."""
    topics: dict[str, list] = {}
    with AnyReader([bag]) as reader:
        for connection, _, raw in reader.messages():
            topics.setdefault(connection.topic, []).append(reader.deserialize(raw, connection.msgtype))
    return topics


def positions(topics: dict[str, list]) -> np.ndarray:
    """The camera positions of an episode bag, one per frame."""
    return np.array([[m.pose.position.x, m.pose.position.y, m.pose.position.z] for m in topics['/camera_pose']])
