"""A lossy, delayed Ethernet link in user space: two TAP devices and the frames between them.

What ``tc netem loss P delay D`` does on a veth pair, for kernels without sch_netem: each
frame read from one TAP device is dropped with probability ``--loss`` (a seeded random
stream, so a run is repeatable) or written to the other device ``--delay`` seconds later,
in order. The devices are created here (named as given) and may then be moved into network
namespaces; this process keeps their file descriptors. It prints ``ready`` once both
exist, and on SIGTERM or SIGINT the frames it forwarded and dropped, as JSON.

    python lossy_link.py --loss 0.02 --delay 0.02 tap_a tap_b
"""

from __future__ import annotations

import argparse
import fcntl
import heapq
import json
import os
import random
import select
import signal
import struct
import sys
import time

TUNSETIFF = 0x400454CA
IFF_TAP, IFF_NO_PI = 0x0002, 0x1000
MAX_FRAME = 65536


def open_tap(name: str) -> int:
    """A new TAP device called ``name`` (Ethernet frames, no packet info); its file descriptor."""
    fd = os.open('/dev/net/tun', os.O_RDWR | os.O_NONBLOCK)
    fcntl.ioctl(fd, TUNSETIFF, struct.pack('16sH', name.encode(), IFF_TAP | IFF_NO_PI))
    return fd


def forward(ends: tuple[int, int], *, loss: float, delay: float, seed: int) -> dict:
    """Frames from each end to the other, lost or delayed, until a signal ends it; the counts."""
    rng = random.Random(seed)
    queue: list[tuple[float, int, int, bytes]] = []  # (due, order, to, frame)
    counts = {'forwarded': 0, 'dropped': 0}
    stopping = []
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stopping.append(True))
    order = 0
    while not stopping:
        timeout = max(0.0, queue[0][0] - time.monotonic()) if queue else 0.5
        try:
            readable, _, _ = select.select(list(ends), [], [], timeout)
        except InterruptedError:
            continue
        for fd in readable:
            try:
                frame = os.read(fd, MAX_FRAME)
            except BlockingIOError:
                continue
            if rng.random() < loss:
                counts['dropped'] += 1
                continue
            order += 1
            heapq.heappush(queue, (time.monotonic() + delay, order, ends[1] if fd == ends[0] else ends[0], frame))
        now = time.monotonic()
        while queue and queue[0][0] <= now:
            _, _, to, frame = heapq.heappop(queue)
            try:
                os.write(to, frame)
                counts['forwarded'] += 1
            except OSError:  # the device is down or its queue full: the frame is lost, as on a wire
                counts['dropped'] += 1
    return counts


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('names', nargs=2, help='the two TAP devices to create')
    parser.add_argument('--loss', type=float, default=0.0, help='share of frames dropped, each way')
    parser.add_argument('--delay', type=float, default=0.0, help='seconds each frame takes, each way')
    parser.add_argument('--seed', type=int, default=0, help='seed of the loss')
    args = parser.parse_args()
    ends = (open_tap(args.names[0]), open_tap(args.names[1]))
    print('ready', flush=True)
    counts = forward(ends, loss=args.loss, delay=args.delay, seed=args.seed)
    print(json.dumps(counts), flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
