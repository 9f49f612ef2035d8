"""Rate at which a subscriber in another process receives the bridge's colour + depth + points2.

Starts sim_bridge as its own process, subscribes here (reliable, transient local,
as the bridge publishes), sends the scripted tour of the scene and counts what
arrives per topic until the bridge reports the tour done. Reports frames/s, MB/s
and dropped frames, with and without points2.

    source scripts/env.sh && python bench/bridge_receive_rate.py --scene apartment
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import time

import rclpy
from asr_msgs.msg import EpisodeStatus
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CameraInfo, Image, PointCloud2
from std_msgs.msg import Header

from asr_common.ros_convert import pose_msg
from asr_sim_bridge.sim.builtin_scenes import builtin_scene
from asr_sim_bridge.sim.tour import scripted_tour

TOPICS = {'rgb/image_raw': Image, 'depth_to_rgb/image_raw': Image, 'points2': PointCloud2}


def run(scene_name: str, *, points: bool, size: int) -> dict:
    bridge = subprocess.Popen(
        ['sim_bridge', '--ros-args', '-p', f'scene:={scene_name}',
         '-p', 'frame_budget:=1000', '-p', 'wait_for_subscribers:=1',
         '-p', f'publish_points:={str(points).lower()}', '-p', f'width:={size}', '-p', f'height:={size}'],
        stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT,
    )
    node = rclpy.create_node('receive_rate_bench')
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    arrivals: dict[str, list[float]] = {t: [] for t in TOPICS if points or t != 'points2'}
    sizes = {t: 0 for t in arrivals}

    def on_message(topic: str, msg) -> None:
        arrivals[topic].append(time.perf_counter())
        sizes[topic] += len(msg.data)

    for topic in arrivals:
        node.create_subscription(TOPICS[topic], topic, lambda m, t=topic: on_message(t, m), qos)
    infos: list[CameraInfo] = []  # not measured: the bridge's first frame waits for a consumer of its camera info
    node.create_subscription(CameraInfo, 'rgb/camera_info', infos.append, qos)
    statuses: list[EpisodeStatus] = []
    node.create_subscription(EpisodeStatus, 'episode_status', statuses.append, qos)
    path_pub = node.create_publisher(Path, 'plan', QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                                              durability=DurabilityPolicy.TRANSIENT_LOCAL))
    tour = scripted_tour(builtin_scene(scene_name, 0))
    deadline = time.monotonic() + 300
    while not (arrivals['rgb/image_raw'] and path_pub.get_subscription_count()) and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    header = Header(frame_id='map')
    path_pub.publish(Path(header=header, poses=[PoseStamped(header=header, pose=pose_msg(p)) for p in tour]))

    def finished() -> bool:
        if not statuses or statuses[-1].motions < 1 or statuses[-1].motion != EpisodeStatus.MOTION_IDLE:
            return False
        return all(len(a) >= statuses[-1].frames_used for a in arrivals.values())

    while not finished() and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    end = time.monotonic() + 2.0  # anything late still counts
    while time.monotonic() < end and not finished():
        rclpy.spin_once(node, timeout_sec=0.05)
    frames = statuses[-1].frames_used
    node.destroy_node()
    bridge.send_signal(signal.SIGINT)
    bridge.wait(timeout=60)
    colour = arrivals['rgb/image_raw']
    span = colour[-1] - colour[1] if len(colour) > 2 else float('nan')  # from the first moving frame
    return {
        'points2': points, 'frames': frames, 'frames_per_s': (len(colour) - 2) / span,
        'mb_per_s': sum(sizes.values()) * (len(colour) - 2) / len(colour) / span / 1e6,
        'dropped': {t: frames - len(a) for t, a in arrivals.items()},
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--scene', default='apartment')
    parser.add_argument('--size', type=int, default=512)
    args = parser.parse_args()
    if 'install' not in os.environ.get('AMENT_PREFIX_PATH', ''):
        raise SystemExit('bridge_receive_rate: source scripts/env.sh first.')
    rclpy.init()
    results = [run(args.scene, points=p, size=args.size) for p in (True, False)]
    rclpy.shutdown()
    for r in results:
        print(f"{args.scene} {args.size}x{args.size} "
              f"{'colour+depth+points2' if r['points2'] else 'colour+depth        '}: "
              f"{r['frames']} frames, {r['frames_per_s']:.1f} frames/s received, {r['mb_per_s']:.1f} MB/s, "
              f"dropped {r['dropped']}")
    print(f"points2 costs {results[1]['frames_per_s'] / results[0]['frames_per_s']:.2f}x in frame rate")
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
