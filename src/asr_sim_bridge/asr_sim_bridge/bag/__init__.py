"""Episode bags: rosbag2 folders with MCAP storage, written and repaired without ROS."""

from asr_sim_bridge.bag.errors import BagError, ConfigError
from asr_sim_bridge.bag.topics import TopicSpec, parse_topic_specs
from asr_sim_bridge.bag.typestore import build_typestore
from asr_sim_bridge.bag.writer import EpisodeBagWriter

__all__ = [
    'BagError',
    'ConfigError',
    'EpisodeBagWriter',
    'TopicSpec',
    'build_typestore',
    'parse_topic_specs',
]
