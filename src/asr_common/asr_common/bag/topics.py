"""The recorder's topic list: ``"<topic> <package>/msg/<Type>"`` entries."""

from __future__ import annotations

import importlib
import re
from typing import NamedTuple

from asr_common.errors import ConfigError

_TOPIC = re.compile(r'^~?/?[A-Za-z_{][A-Za-z0-9_/{}~]*$')
_MSGTYPE = re.compile(r'^([A-Za-z][A-Za-z0-9_]*)/(?:msg/)?([A-Z][A-Za-z0-9]*)$')


# Every topic of the node set, relative names resolved in the recorder's namespace. A listed topic that
# never gets a publisher is simply not in the bag.
EPISODE_TOPICS = (
    'rgb/image_raw sensor_msgs/msg/Image',
    'rgb/camera_info sensor_msgs/msg/CameraInfo',
    'depth_to_rgb/image_raw sensor_msgs/msg/Image',
    'depth_to_rgb/camera_info sensor_msgs/msg/CameraInfo',
    'points2 sensor_msgs/msg/PointCloud2',
    'camera_pose geometry_msgs/msg/PoseStamped',
    'odom nav_msgs/msg/Odometry',
    '/tf tf2_msgs/msg/TFMessage',
    '/tf_static tf2_msgs/msg/TFMessage',
    '/clock rosgraph_msgs/msg/Clock',
    'episode_status asr_msgs/msg/EpisodeStatus',
    'map_updated asr_msgs/msg/MapUpdated',
    'occupancy sensor_msgs/msg/PointCloud2',
    'free_space sensor_msgs/msg/PointCloud2',
    'frontiers sensor_msgs/msg/PointCloud2',
    'rois sensor_msgs/msg/PointCloud2',
    'gaussians sensor_msgs/msg/PointCloud2',
    'decision_request asr_msgs/msg/DecisionRequest',
    'graph asr_msgs/msg/TopoGraph',
    'bev asr_msgs/msg/BevImage',
    'graph_markers visualization_msgs/msg/MarkerArray',
    'goal_pose geometry_msgs/msg/PoseStamped',
    'base_goal geometry_msgs/msg/PoseStamped',
    'goal geometry_msgs/msg/PoseStamped',
    'plan nav_msgs/msg/Path',
    'view_plan nav_msgs/msg/Path',
    'decision_record asr_msgs/msg/DecisionRecord',
    'episode_result asr_msgs/msg/EpisodeResult',
)


class TopicSpec(NamedTuple):
    """One topic to record and the message type it carries."""

    name: str
    msgtype: str  # canonical 'pkg/msg/Type'


def canonical_msgtype(text: str) -> str:
    """Return ``pkg/msg/Type`` for ``pkg/msg/Type`` or ``pkg/Type``."""
    match = _MSGTYPE.match(text.strip())
    if not match:
        raise ConfigError(f"'{text}' is not a message type name like 'sensor_msgs/msg/Image'.")
    return f'{match.group(1)}/msg/{match.group(2)}'


def parse_topic_specs(entries: list[str]) -> list[TopicSpec]:
    """Parse and validate topic list entries; raise ConfigError on the first bad one."""
    specs: list[TopicSpec] = []
    seen: set[str] = set()
    for entry in entries:
        parts = entry.split()
        if len(parts) != 2:
            raise ConfigError(
                f"Topic entry '{entry}' must be '<topic> <package>/msg/<Type>', "
                "e.g. 'rgb/image_raw sensor_msgs/msg/Image'."
            )
        name, msgtype = parts
        if not _TOPIC.match(name) or '//' in name or name.endswith('/'):
            raise ConfigError(f"'{name}' in topic entry '{entry}' is not a valid ROS topic name.")
        if name in seen:
            raise ConfigError(f"Topic '{name}' is listed twice.")
        seen.add(name)
        specs.append(TopicSpec(name, canonical_msgtype(msgtype)))
    if not specs:
        raise ConfigError('The topic list is empty: nothing to record.')
    return specs


def import_message_class(msgtype: str) -> type:
    """Import the generated Python class of ``pkg/msg/Type``; raise ConfigError if absent."""
    package, _, name = canonical_msgtype(msgtype).split('/')
    try:
        module = importlib.import_module(f'{package}.msg')
    except ImportError:
        raise ConfigError(
            f"Message type '{msgtype}' is not installed: no Python package '{package}' "
            "in this environment (was the workspace built and sourced?)."
        ) from None
    cls = getattr(module, name, None)
    if not isinstance(cls, type):
        raise ConfigError(f"Message type '{msgtype}' is not installed: '{package}' has no message '{name}'.")
    return cls
