"""Recorder throughput: 512x512 colour + depth (+ info, pose, status, clock) over DDS into a bag.

For each publishing rate it runs the demo publisher and the episode recorder as
separate processes, then reads the bag back and reports MB/s and messages/s over
the recording span, dropped messages per topic, the recorder's CPU use and the
ratio of achieved to requested frame rate. Run it through the workspace:

    source scripts/env.sh && python bench/recorder_throughput.py --rates 30 60 90
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import psutil
from mcap.reader import make_reader

from asr_sim_bridge.demo_publisher_node import PUBLISHED_TOPICS

TOPICS = PUBLISHED_TOPICS


def run_once(*, rate: float, frames: int, size: int, compress: bool, workdir: Path) -> dict:
    bag = workdir / f'bench_{rate:g}hz_{"zstd" if compress else "raw"}'
    topic_list = '[' + ','.join(f'"{t}"' for t in TOPICS) + ']'
    recorder = subprocess.Popen(
        ['episode_recorder', '--ros-args', '-p', f'output:={bag}', '-p', f'topics:={topic_list}',
         '-p', f'compress:={str(compress).lower()}'],
        stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT,
    )
    started = time.monotonic()
    publisher = subprocess.run(
        ['demo_publisher', '--ros-args', '-p', f'rate:={rate}', '-p', f'frames:={frames}',
         '-p', f'width:={size}', '-p', f'height:={size}'],
        capture_output=True, text=True, check=True,
    )
    cpu = psutil.Process(recorder.pid).cpu_times()
    recorder_cpu_s = cpu.user + cpu.system
    recorder.send_signal(signal.SIGINT)
    recorder.wait(timeout=60)
    wall = time.monotonic() - started
    with (bag / f'{bag.name}.mcap').open('rb') as stream:
        reader = make_reader(stream)
        counts: dict[str, int] = {}
        payload = 0
        first = last = None
        for _, channel, message in reader.iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            payload += len(message.data)
            first = message.log_time if first is None else min(first, message.log_time)
            last = message.log_time if last is None else max(last, message.log_time)
    span = (last - first) / 1e9
    expected = {('/' + t.split()[0].lstrip('/')): frames for t in TOPICS}
    dropped = {t: expected[t] - counts.get(t, 0) for t in expected}
    messages = sum(counts.values())
    achieved_rate = (counts.get('/rgb/image_raw', 1) - 1) / span if span > 0 else 0.0
    assert 'acknowledged' in publisher.stderr + publisher.stdout
    return {
        'rate_hz': rate, 'frames': frames, 'size': size, 'compress': compress,
        'span_s': round(span, 3), 'payload_mb': round(payload / 1e6, 1),
        'mb_per_s': round(payload / 1e6 / span, 1), 'messages_per_s': round(messages / span, 1),
        'achieved_frame_rate_hz': round(achieved_rate, 1), 'achieved_over_requested': round(achieved_rate / rate, 3),
        'dropped': sum(dropped.values()), 'dropped_by_topic': {k: v for k, v in dropped.items() if v},
        'recorder_cpu_percent': round(100 * recorder_cpu_s / wall, 1),
        'bag_mb': round(sum(f.stat().st_size for f in bag.iterdir()) / 1e6, 1),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--rates', type=float, nargs='+', default=[30.0, 60.0, 90.0], help='frame rates in Hz')
    parser.add_argument('--seconds', type=float, default=10.0, help='recording length per rate')
    parser.add_argument('--size', type=int, default=512, help='image width and height')
    parser.add_argument('--no-compress', action='store_true', help='also measure without zstd')
    parser.add_argument('--json', type=Path, help='write the results here')
    args = parser.parse_args()
    if 'install' not in os.environ.get('AMENT_PREFIX_PATH', ''):
        print('recorder_throughput: source scripts/env.sh first.', file=sys.stderr)
        return 2
    results = []
    with tempfile.TemporaryDirectory(prefix='asr_bench_') as tmp:
        for compress in ([True, False] if args.no_compress else [True]):
            for rate in args.rates:
                result = run_once(rate=rate, frames=int(rate * args.seconds), size=args.size,
                                  compress=compress, workdir=Path(tmp))
                results.append(result)
                print(
                    f"{result['rate_hz']:>5g} Hz {'zstd' if compress else 'raw '}  "
                    f"{result['mb_per_s']:>6.1f} MB/s  {result['messages_per_s']:>6.1f} msg/s  "
                    f"achieved/requested {result['achieved_over_requested']:.3f}  "
                    f"dropped {result['dropped']}  recorder CPU {result['recorder_cpu_percent']:.0f} %  "
                    f"bag {result['bag_mb']} MB", flush=True,
                )
    if args.json:
        args.json.write_text(json.dumps(results, indent=2))
    return 0


if __name__ == '__main__':
    sys.exit(main())
