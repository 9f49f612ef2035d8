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
    frame_size: tuple[int, int] | None = None  # the colour frames' (width, height), from their camera info


def read_episode(path: Path | str, *, pose_topic: str = '/camera_pose', status_topic: str = '/episode_status',
                 info_topic: str = '/rgb/camera_info') -> Episode:
    """The scene, seed, camera positions and frame size recorded in a bag; raises BagError if it cannot be read."""
    scene, seed, positions, size = None, None, [], None
    if not Path(path).is_dir():
        raise BagError(f"Cannot read bag '{path}': it is not a bag folder.")
    try:
        with AnyReader([Path(path)]) as reader:
            wanted = [c for c in reader.connections if c.topic in (pose_topic, status_topic, info_topic)]
            for connection, _, raw in reader.messages(connections=wanted):
                if connection.topic == info_topic and size is not None:
                    continue
                msg = reader.deserialize(raw, connection.msgtype)
                if connection.topic == pose_topic:
                    p = msg.pose.position
                    positions.append((p.x, p.y, p.z))
                elif connection.topic == info_topic:
                    size = (int(msg.width), int(msg.height))
                elif msg.scene:
                    scene, seed = msg.scene, int(msg.seed)
    except (AnyReaderError, OSError) as exc:
        raise BagError(f"Cannot read bag '{path}': {exc}.") from None
    return Episode(scene, seed, np.array(positions, dtype=float).reshape(-1, 3), size)
