"""Publishes random messages of every asr_msgs type and the standard types the design uses.

Run as its own process by the tests: it waits until each topic has a subscriber,
publishes ``--count`` messages per topic, waits for the acknowledgements and writes
what it sent (plain data) to ``--out`` as JSON.
"""

from __future__ import annotations

import argparse
import json
import random
import sys
import time
from pathlib import Path

import rclpy
from rclpy.duration import Duration
from rclpy.qos import QoSProfile, ReliabilityPolicy

sys.path.insert(0, str(Path(__file__).resolve().parent))
from random_messages import message_class, random_message, to_plain  # noqa: E402

ASR_TYPES = [
    'asr_msgs/msg/TopoGraph', 'asr_msgs/msg/BevImage', 'asr_msgs/msg/EpisodeStatus',
    'asr_msgs/msg/DecisionRecord', 'asr_msgs/msg/DecisionRequest', 'asr_msgs/msg/MapUpdated',
]
STANDARD_TYPES = [
    'sensor_msgs/msg/Image', 'sensor_msgs/msg/CameraInfo', 'sensor_msgs/msg/PointCloud2',
    'geometry_msgs/msg/PoseStamped', 'nav_msgs/msg/Odometry', 'nav_msgs/msg/Path',
    'rosgraph_msgs/msg/Clock', 'visualization_msgs/msg/MarkerArray', 'std_msgs/msg/Header', 'tf2_msgs/msg/TFMessage',
]
ALL_TYPES = ASR_TYPES + STANDARD_TYPES


def topic_for(msgtype: str) -> str:
    package, _, name = msgtype.split('/')
    return f'/roundtrip/{package}/{name}'


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--out', required=True, type=Path)
    parser.add_argument('--count', type=int, default=3)
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--timeout', type=float, default=30.0)
    args = parser.parse_args()
    rclpy.init()
    node = rclpy.create_node('publish_all_types')
    qos = QoSProfile(depth=args.count, reliability=ReliabilityPolicy.RELIABLE)
    publishers = {t: node.create_publisher(message_class(t), topic_for(t), qos) for t in ALL_TYPES}
    deadline = time.monotonic() + args.timeout
    while any(p.get_subscription_count() == 0 for p in publishers.values()):
        if time.monotonic() > deadline:
            node.get_logger().error('no subscriber on every topic')
            return 1
        rclpy.spin_once(node, timeout_sec=0.05)
    rng = random.Random(args.seed)
    sent: dict[str, list] = {}
    for msgtype, publisher in publishers.items():
        for _ in range(args.count):
            msg = random_message(message_class(msgtype), rng)
            publisher.publish(msg)
            sent.setdefault(topic_for(msgtype), []).append(to_plain(msg))
    acked = all(p.wait_for_all_acked(Duration(seconds=10.0)) for p in publishers.values())
    args.out.write_text(json.dumps(sent))
    node.destroy_node()
    rclpy.try_shutdown()
    return 0 if acked else 1


if __name__ == '__main__':
    sys.exit(main())
