"""An rclpy node that publishes until the episode recorder subscribes, then crashes (launcher tests)."""

import time

import rclpy
from asr_msgs.msg import EpisodeStatus


def main() -> None:
    rclpy.init()
    node = rclpy.create_node('crashing_node')
    publisher = node.create_publisher(EpisodeStatus, 'episode_status', 10)
    deadline = time.monotonic() + 30
    while publisher.get_subscription_count() == 0 and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    publisher.publish(EpisodeStatus(episode_id='crash', message='about to crash'))
    publisher.wait_for_all_acked()
    raise RuntimeError('simulated crash of a node')


if __name__ == '__main__':
    main()
