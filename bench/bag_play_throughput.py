"""Player throughput: asr_bag_play republishing RGB-D bags over DDS to a subscriber in another process.

For each camera profile it writes a zstd MCAP bag as the recorder does (colour, depth and their
camera_info, the pose; 30 Hz for ``--seconds``), plays it with ``asr_bag_play --rate R`` for each
rate into a raw subscriber process, and reports the frames per second and MB/s that arrived,
the ratio to the requested frame rate, the messages lost, the gaps between colour frames as they
arrived and the player's CPU use. Fast DDS's transports are the environment's (give
``FASTDDS_BUILTIN_TRANSPORTS=LARGE_DATA`` to compare with the default):

    source scripts/env.sh && python bench/bag_play_throughput.py --rates 1 2 4
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

PROFILES = {'sim 512x512': (512, 512, 'rgb8', 3), 'azure_kinect 1280x720': (1280, 720, 'bgra8', 4)}
TOPICS = {'/rgb/image_raw': 'sensor_msgs/msg/Image', '/depth_to_rgb/image_raw': 'sensor_msgs/msg/Image',
          '/rgb/camera_info': 'sensor_msgs/msg/CameraInfo', '/depth_to_rgb/camera_info': 'sensor_msgs/msg/CameraInfo',
          '/camera_pose': 'geometry_msgs/msg/PoseStamped'}
FRAME_HZ = 30.0


def write_bag(path: Path, *, width: int, height: int, encoding: str, channels: int, frames: int) -> None:
    """A recorder-layout bag of textured-noise frames (what zstd cannot squeeze much)."""
    from rosbags.typesys import Stores, get_typestore  # noqa: PLC0415

    from asr_common.bag.writer import EpisodeBagWriter  # noqa: PLC0415

    store = get_typestore(Stores.ROS2_JAZZY)
    types = store.types
    writer = EpisodeBagWriter(path, typestore=store)
    for topic, msgtype in TOPICS.items():
        writer.add_topic(topic, msgtype)
    rng = np.random.default_rng(0)
    colour = rng.integers(0, 256, (height, width, channels), dtype=np.uint8)
    depth = (rng.integers(500, 4000, (height, width)).astype(np.uint16))
    start = 1_700_000_000_000_000_000
    for i in range(frames):
        stamp_ns = start + int(i * 1e9 / FRAME_HZ)
        header = types['std_msgs/msg/Header'](types['builtin_interfaces/msg/Time'](*divmod(stamp_ns, 10**9)),
                                              'rgb_camera_link')
        image = types['sensor_msgs/msg/Image']
        rolled = np.roll(colour, i, axis=1)
        messages = {
            '/rgb/image_raw': image(header, height, width, encoding, 0, width * channels, rolled.reshape(-1)),
            '/depth_to_rgb/image_raw': image(header, height, width, '16UC1', 0, width * 2,
                                             np.roll(depth, i, axis=1).view(np.uint8).reshape(-1)),
        }
        for topic in ('/rgb/camera_info', '/depth_to_rgb/camera_info'):
            messages[topic] = camera_info(types, header, width, height)
        pose = types['geometry_msgs/msg/Pose'](types['geometry_msgs/msg/Point'](0.0, 0.0, 1.0),
                                               types['geometry_msgs/msg/Quaternion'](0.0, 0.0, 0.0, 1.0))
        messages['/camera_pose'] = types['geometry_msgs/msg/PoseStamped'](header, pose)
        for topic, message in messages.items():
            writer.write(topic, stamp_ns, store.serialize_cdr(message, TOPICS[topic]))
    writer.close()


def camera_info(types, header, width: int, height: int):
    roi = types['sensor_msgs/msg/RegionOfInterest'](0, 0, 0, 0, False)
    k = np.array([width / 2, 0, width / 2, 0, width / 2, height / 2, 0, 0, 1], dtype=np.float64)
    p = np.array([width / 2, 0, width / 2, 0, 0, width / 2, height / 2, 0, 0, 0, 1, 0], dtype=np.float64)
    return types['sensor_msgs/msg/CameraInfo'](header, height, width, 'plumb_bob', np.zeros(5), k,
                                                np.eye(3).reshape(-1), p, 0, 0, roi)


def subscriber(out: Path, expected: int) -> None:
    """Count what arrives per topic (raw, reliable, volatile) until ``expected`` messages or 60 s of silence."""
    import rclpy  # noqa: PLC0415
    from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: PLC0415

    from asr_common.bag.topics import import_message_class  # noqa: PLC0415

    rclpy.init()
    node = rclpy.create_node('bag_play_bench_subscriber')
    counts = dict.fromkeys(TOPICS, 0)
    payload = [0]
    times: list[float] = []

    def on_message(topic: str, raw: bytes) -> None:
        counts[topic] += 1
        payload[0] += len(raw)
        if topic == '/rgb/image_raw':
            times.append(time.monotonic())

    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    subs = [node.create_subscription(import_message_class(m), t, lambda raw, t=t: on_message(t, raw), qos, raw=True)
            for t, m in TOPICS.items()]
    print('subscribed', flush=True)
    last = time.monotonic()
    while sum(counts.values()) < expected and time.monotonic() - last < 60:
        before = sum(counts.values())
        rclpy.spin_once(node, timeout_sec=0.1)
        if sum(counts.values()) != before:
            last = time.monotonic()
    out.write_text(json.dumps({'counts': counts, 'bytes': payload[0], 'times': times}))
    del subs
    node.destroy_node()
    rclpy.shutdown()


def play_once(bag: Path, *, rate: float, frames: int, workdir: Path) -> dict:
    result_file = workdir / f'received_{bag.name}_{rate:g}.json'
    sub = subprocess.Popen([sys.executable, __file__, '--subscriber', str(result_file), str(frames * len(TOPICS))],
                           stdout=subprocess.PIPE, text=True)
    assert sub.stdout.readline().strip() == 'subscribed'
    player = subprocess.Popen(['asr_bag_play', str(bag), '--rate', str(rate), '--no-progress',
                               '--wait-for', *TOPICS], stderr=subprocess.PIPE, text=True)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    started = time.monotonic()
    _, stderr = player.communicate(timeout=600)
    wall = time.monotonic() - started
    after = resource.getrusage(resource.RUSAGE_CHILDREN)  # the player's alone: the subscriber is not reaped yet
    cpu_share = (after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime) / wall
    sub.wait(timeout=120)
    received = json.loads(result_file.read_text())
    times = received['times']
    span = times[-1] - times[0] if len(times) > 1 else float('nan')
    fps = (len(times) - 1) / span if len(times) > 1 else 0.0
    gaps_ms = np.diff(times) * 1e3 if len(times) > 1 else np.zeros(1)
    played = next((line for line in stderr.splitlines() if 'Played' in line), stderr[-300:])
    return {'rate': rate, 'frames_received': received['counts']['/rgb/image_raw'], 'frames': frames,
            'lost': frames * len(TOPICS) - sum(received['counts'].values()),
            'fps': fps, 'requested_fps': FRAME_HZ * rate, 'MB_per_s': received['bytes'] / 1e6 / span,
            'gap_median_ms': float(np.median(gaps_ms)), 'gap_max_ms': float(gaps_ms.max()),
            'player_cpu': cpu_share, 'player_line': played.split(']: ')[-1]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--rates', type=float, nargs='+', default=[1.0, 2.0, 4.0])
    parser.add_argument('--seconds', type=float, default=10.0, help='bag length at 30 Hz')
    parser.add_argument('--profiles', nargs='+', default=list(PROFILES), choices=list(PROFILES))
    parser.add_argument('--subscriber', nargs=2, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.subscriber:
        subscriber(Path(args.subscriber[0]), int(args.subscriber[1]))
        return
    frames = int(args.seconds * FRAME_HZ)
    with tempfile.TemporaryDirectory() as tmp:
        workdir = Path(tmp)
        for profile in args.profiles:
            width, height, encoding, channels = PROFILES[profile]
            bag = workdir / profile.split()[0]
            write_bag(bag, width=width, height=height, encoding=encoding, channels=channels, frames=frames)
            size = sum(f.stat().st_size for f in bag.iterdir()) / 1e6
            print(f'{profile}: {frames} frames, bag {size:.0f} MB on disk')
            for rate in args.rates:
                row = play_once(bag, rate=rate, frames=frames, workdir=workdir)
                print(f"  rate {rate:g}: {row['fps']:.1f} frames/s of {row['requested_fps']:.0f} requested "
                      f"(ratio {row['fps'] / row['requested_fps']:.3f}), {row['MB_per_s']:.1f} MB/s, "
                      f"lost {row['lost']} of {frames * len(TOPICS)}, "
                      f"colour frame gaps median {row['gap_median_ms']:.1f} ms max {row['gap_max_ms']:.0f} ms, "
                      f"player CPU {row['player_cpu']:.0%}; "
                      f"player: {row['player_line']}", flush=True)


if __name__ == '__main__':
    main()
