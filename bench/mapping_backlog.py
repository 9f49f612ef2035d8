"""The mapping node's backlog when frames come at a moving robot's pace, not when the mapper is ready.

Plays a recorded episode's frames (colour, depth, camera info, camera pose, episode status) with
asr_bag_play at ``--rate`` times the recorded pace into a mapping node at the full profile, over DDS,
and records every map_updated: the keyframes waiting behind each one integrated (``frames_waiting``)
and the frames integrated over time. Prints the pace offered and taken, the backlog in each quarter
of the episode, and writes a plot of both. The main job's 200 frames span about 170 s, so
``--rate 1.7`` offers 2 frames a second, a robot at 0.5 m/s with a keyframe every 0.3 m (in bursts
while it drives, none while it decides).

    source scripts/env.sh && python bench/mapping_backlog.py bags/explore_X --rate 1.7
"""

from __future__ import annotations

import argparse
import signal
import subprocess
import sys
import time
from pathlib import Path

import matplotlib
import numpy as np
import rclpy
from asr_msgs.msg import MapUpdated
from geometry_msgs.msg import PoseStamped
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosbags.highlevel import AnyReader

from asr_common import node_runtime

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402

Updates = list[tuple[float, MapUpdated]]  # (arrival time, message)
FRAME_TOPICS = ('/rgb/image_raw', '/depth_to_rgb/image_raw', '/rgb/camera_info', '/camera_pose', '/episode_status')


def play(bag: Path, rate: float, offered: list[float], *, timeout: float, log: Path) -> tuple[Updates, float]:
    """The map updates (arrival time, message) while the bag plays and its backlog drains, and when playing
    ended; ``offered`` gets the arrival time of each frame's camera pose here, as the mapping node's would be.
    The mapping node's log goes to ``log``."""
    mapping = subprocess.Popen(['mapping'], stdout=log.open('w'), stderr=subprocess.STDOUT)
    node = rclpy.create_node('mapping_backlog_bench')
    updates: Updates = []
    node.create_subscription(MapUpdated, 'map_updated', lambda m: updates.append((time.monotonic(), m)),
                             node_runtime.reliable_latched(100))
    node.create_subscription(PoseStamped, 'camera_pose', lambda _: offered.append(time.monotonic()),
                             QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
    player = subprocess.Popen(['asr_bag_play', str(bag), '--rate', str(rate), '--no-progress', '--topics',
                               *FRAME_TOPICS, '--wait-for', '/rgb/image_raw', '/camera_pose'],
                              stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
    started = time.monotonic()
    while player.poll() is None and time.monotonic() - started < timeout:
        rclpy.spin_once(node, timeout_sec=0.05)
    ended = time.monotonic()
    deadline = ended + 120  # the backlog left when the last frame is played drains
    while time.monotonic() < deadline and not (updates and updates[-1][1].frames_waiting == 0
                                                and time.monotonic() - updates[-1][0] > 5.0):
        rclpy.spin_once(node, timeout_sec=0.05)
    node.destroy_node()
    for process in (player, mapping):
        if process.poll() is None:
            process.send_signal(signal.SIGINT)
            process.wait(timeout=60)
    return updates, ended


def recorded_pace(bag: Path) -> tuple[int, float]:
    """The bag's camera poses (one a frame) and the seconds between its first and last."""
    with AnyReader([bag]) as reader:
        stamps = [t for _, t, _ in reader.messages([c for c in reader.connections if c.topic == '/camera_pose'])]
    return len(stamps), (stamps[-1] - stamps[0]) / 1e9


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('bag', type=Path)
    parser.add_argument('--rate', type=float, default=1.7, help="times the recorded pace (default 1.7)")
    parser.add_argument('--plot', type=Path, default=Path('bench/mapping_backlog.png'))
    parser.add_argument('--timeout', type=float, default=900.0)
    parser.add_argument('--node-log', type=Path, default=Path('bench/mapping_backlog.log'),
                        help="the mapping node's log (default bench/mapping_backlog.log)")
    args = parser.parse_args()
    rclpy.init()
    try:
        offered: list[float] = []
        updates, ended = play(args.bag, args.rate, offered, timeout=args.timeout, log=args.node_log)
    finally:
        rclpy.shutdown()
    integrated, count = [], 0
    for arrival, update in updates:  # one per integrated frame (drops and skips repeat the last count)
        if update.frames_integrated > count:
            integrated.append((arrival, update))
            count = update.frames_integrated
    if not integrated:
        print('no frame was integrated', file=sys.stderr)
        return 1
    first = integrated[0][0]
    times = np.array([t for t, _ in integrated]) - first
    waiting = np.array([m.frames_waiting for _, m in integrated])
    counts = np.array([m.frames_integrated for _, m in integrated])
    last = integrated[-1][1]
    frames, seconds = recorded_pace(args.bag)
    span = ended - first
    print(f'{args.bag} at {args.rate}x: {frames} frames offered at {(frames - 1) * args.rate / seconds:.2f} frames/s '
          f'on average; {last.frames_integrated} integrated, {last.frames_skipped} skipped, {last.frames_dropped} '
          f'dropped; the last integrated {times[-1] - span:+.1f} s after the last was played')
    print(f'  time a frame: mean {np.mean([m.update_time for _, m in integrated]):.3f} s')
    # End to end: frames whose pose has arrived (here, as at the node) and that the map has not taken in yet,
    # wherever they wait (DDS's reader queues while the node integrates, the pairing, the node's queue).
    taken = np.array([m.frames_integrated + m.frames_skipped + m.frames_dropped for _, m in integrated])
    behind = np.searchsorted(np.array(offered) - first, times, side='right') - taken
    quarters = np.array_split(np.arange(len(waiting)), 4)
    for label, values in (("the node's frames_waiting", waiting), ('frames arrived and not yet taken in', behind)):
        print(f'  {label}, by quarter of the episode (mean / max): ' +
              ', '.join(f'{values[q].mean():.2f} / {values[q].max()}' for q in quarters if len(q)))
    figure, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
    top.step(times, behind, where='post', label='arrived, not yet taken in')
    top.step(times, waiting, where='post', label="the node's frames_waiting")
    top.set_ylabel('frames')
    top.legend(fontsize=8)
    top.set_title(f'mapping backlog, {args.bag.name} played at {args.rate}x')
    bottom.plot(times, counts, label='integrated')
    bottom.axvline(span, color='grey', linestyle=':', label='the last frame played')
    bottom.set_xlabel('seconds since the first frame was integrated')
    bottom.set_ylabel('frames')
    bottom.legend(fontsize=8)
    figure.tight_layout()
    figure.savefig(args.plot, dpi=100)
    print(f'  plot: {args.plot}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
