"""What a recorded episode says about where it ran: the simulated scene and seed, and the camera's path."""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.highlevel.anyreader import AnyReaderError

from asr_common.errors import BagError


class Episode(NamedTuple):
    """What the metrics need from a bag: the scene it simulated and where the camera went."""

    scene: str | None
    seed: int | None
    positions: np.ndarray  # (N, 3)


def read_episode(path: Path | str, *, pose_topic: str = '/camera_pose',
                 status_topic: str = '/episode_status') -> Episode:
    """The scene, seed and camera positions recorded in a bag; raises BagError if it cannot be read."""
    scene, seed, positions = None, None, []
    if not Path(path).is_dir():
        raise BagError(f"Cannot read bag '{path}': it is not a bag folder.")
    try:
        with AnyReader([Path(path)]) as reader:
            wanted = [c for c in reader.connections if c.topic in (pose_topic, status_topic)]
            for connection, _, raw in reader.messages(connections=wanted):
                msg = reader.deserialize(raw, connection.msgtype)
                if connection.topic == pose_topic:
                    p = msg.pose.position
                    positions.append((p.x, p.y, p.z))
                elif msg.scene:
                    scene, seed = msg.scene, int(msg.seed)
    except (AnyReaderError, OSError) as exc:
        raise BagError(f"Cannot read bag '{path}': {exc}.") from None
    return Episode(scene, seed, np.array(positions, dtype=float).reshape(-1, 3))
