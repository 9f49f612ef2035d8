"""Where a DDS episode's wall time goes, from its bag, against the same episode run headless.

Reads the recorder's receive times of the decision requests, goals, decision records and map
updates of an episode bag (the main job's, for instance), and splits the span from its first
message to the episode's result into the decisions (the policy's computing, and its waiting for
the map to hold the frames it asks for) and the motions between them (the bridge rendering the
steps to a goal and their frames crossing DDS). The mapping node's own time is given beside it:
its integration (``update_time``), the scoring it serves, and what each map update costs beyond
the integration. With ``--headless`` the same scene, seed and budget run in the headless runner
(``--threads``: its torch threads; the mapping node has one on 2 cores), and the ratio of the two
wall times is printed (the aim: at most 1.3).

    source scripts/env.sh && python bench/node_graph.py bags/explore_X --headless
    python bench/node_graph.py /tmp/episode --run    # runs the main job's episode, with each node's CPU time
"""

from __future__ import annotations

import argparse
import contextlib
import os
import re
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import NamedTuple

import numpy as np
import psutil
from rosbags.highlevel import AnyReader, AnyReaderError

from asr_common.bag.reading import read_topic
from asr_common.threads import limit_threads
from asr_experiments.episode_bag import NoBag
from asr_experiments.headless import load_settings, run_episode

TOPICS = ('/decision_request', '/goal', '/decision_record', '/map_updated', '/episode_result', '/rgb/image_raw')
AIM = 1.3
STARTED = re.compile(r"started '(?P<name>[^']+)' \(pid (?P<pid>\d+)\)")  # the launcher's line for each node


class Timeline(NamedTuple):
    """Receive times (s after the bag's first message) and the messages of the topics that time an episode."""

    times: dict[str, np.ndarray]
    records: list  # DecisionRecord
    updates: list  # (receive time in ns, MapUpdated)


def read_timeline(bag: Path) -> Timeline:
    """The episode's timing messages; SystemExit with one sentence if the bag cannot be read."""
    times: dict[str, list[int]] = {topic: [] for topic in TOPICS}
    records, updates = [], []
    try:
        with AnyReader([bag]) as reader:
            start = reader.start_time
            connections = [c for c in reader.connections if c.topic in times]
            for connection, stamp, raw in reader.messages(connections=connections):
                times[connection.topic].append(stamp)
                if connection.topic == '/decision_record':
                    records.append(reader.deserialize(raw, connection.msgtype))
                elif connection.topic == '/map_updated':
                    updates.append((stamp - start, reader.deserialize(raw, connection.msgtype)))
    except (AnyReaderError, OSError) as error:
        raise SystemExit(f"Cannot read bag '{bag}': {error}.") from None
    missing = [topic for topic in TOPICS if not times[topic]]
    if missing:
        raise SystemExit(f"Bag '{bag}' has no {', '.join(missing)} messages: it is not a closed-loop episode's bag.")
    return Timeline({topic: (np.array(values) - start) / 1e9 for topic, values in times.items()}, records, updates)


def report(timeline: Timeline) -> float:
    """Prints the split of the span; returns the span in seconds."""
    t, records, updates = timeline.times, timeline.records, timeline.updates
    span = float(t['/episode_result'][-1])
    requests, goals = t['/decision_request'], t['/goal']
    decisions = min(len(requests), len(goals))
    deciding = float(np.sum(goals[:decisions] - requests[:decisions]))
    graph = sum(r.graph_time for r in records)
    scoring = sum(r.scoring_time for r in records)
    selection = sum(r.selection_time for r in records)
    computing = graph + scoring + selection
    moving = float(np.sum(requests[1:decisions] - goals[:decisions - 1]))
    before, after = float(requests[0]), span - float(goals[decisions - 1])
    print(f'span {span:.1f} s, the first message to the episode result')
    print(f'  {decisions} decisions, request to goal: {deciding:.1f} s ({deciding / span:.0%})')
    print(f'    computing {computing:.1f} s (graph {graph:.1f}, scoring {scoring:.1f}, selection {selection:.1f})')
    print(f'    waiting for the map to hold the frames asked for: {deciding - computing:.1f} s')
    print(f'  motions, goal to the next request (the bridge renders, frames cross DDS): {moving:.1f} s '
          f'({moving / span:.0%})')
    print(f'  before the first request {before:.1f} s; after the last goal (its motion, the map finishing, the '
          f'episode ending) {after:.1f} s')
    integrated, count = [], 0  # the updates that report a frame integrated (not a skip, a drop or a save)
    for stamp, update in updates:
        if update.frames_integrated > count:
            integrated.append((stamp / 1e9, update.update_time))
            count = update.frames_integrated
    arrivals, integration = np.array(integrated).T
    beyond = np.diff(arrivals) - integration[1:]
    busy = beyond[beyond < np.percentile(beyond, 75)]  # updates that followed one another: the node was busy
    print(f'mapping: {len(integration)} updates, integration {integration.sum():.1f} s '
          f'({integration.mean():.3f} s a frame), scoring served {scoring:.1f} s; between updates that follow '
          f'one another, {np.median(busy):.3f} s a frame beyond the integration (clouds, messages)')
    return span


def headless_seconds(bag: Path) -> float:
    """The wall time of the bag's episode (its scene, seed and budget, from its status) run headless."""
    status = read_topic(bag, '/episode_status')[0]
    settings = load_settings([f'sim_bridge:scene:={status.scene}', f'sim_bridge:seed:={status.seed}',
                              f'sim_bridge:frame_budget:={status.frame_budget}'])
    summary = run_episode(settings, sink=NoBag())
    t = summary.timings
    print(f'headless: {summary.frames} frames, {summary.steps} decisions, {summary.path_length:.2f} m, '
          f'{summary.wall_seconds:.1f} s wall; mapping {np.sum(t.mapping):.1f} s '
          f'({np.mean(t.mapping):.3f} s a frame), decisions {np.sum(t.graph) + np.sum(t.scoring):.1f} s')
    return summary.wall_seconds


def run_launch(bag: Path, params: list[str]) -> dict[str, float]:
    """Runs the main job's launch (explore.launch.yaml) recording into ``bag``, its output in ``<bag>_launch.log``;
    each node's CPU seconds."""
    command = ['asr_launch', 'asr_bringup', 'explore.launch.yaml', '--param', f'episode_recorder:output:={bag}',
               '--param', f'policy:map_directory:={bag}_map', *[f for p in params for f in ('--param', p)]]
    launch = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    nodes: dict[int, str] = {}
    cpu: dict[str, float] = {}

    def sample() -> None:  # the CPU a node has used so far, kept until it exits
        for pid, name in nodes.items():
            with contextlib.suppress(psutil.Error):
                times = psutil.Process(pid).cpu_times()
                cpu[name] = times.user + times.system

    def read() -> None:  # the launch's output goes to <bag>_launch.log
        with open(f'{bag}_launch.log', 'w') as log:
            for line in launch.stdout:
                log.write(line)
                started = STARTED.search(line)
                if started:
                    nodes[int(started['pid'])] = started['name']
    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    while launch.poll() is None:
        sample()
        time.sleep(0.5)  # a sampling period, not a wait for an event
    reader.join()
    if launch.returncode:
        raise SystemExit(f'The launch failed with exit code {launch.returncode}.')
    return cpu


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('bag', type=Path, help="a closed-loop episode's bag (the main job's), or where --run records")
    parser.add_argument('--run', action='store_true',
                        help="run the main job's launch first, recording into BAG, and give each node's CPU time")
    parser.add_argument('--param', action='append', default=[], metavar='NODE:NAME:=VALUE',
                        help='a parameter of the launch run by --run (repeatable)')
    parser.add_argument('--headless', action='store_true', help='also run the same episode headless and compare')
    parser.add_argument('--threads', type=int, default=0,
                        help="torch threads of the headless run (0: torch's default, every core)")
    args = parser.parse_args(argv)
    if args.run:
        if args.bag.exists():
            parser.error(f"{args.bag} exists: --run records a new bag there")
        cpu = run_launch(args.bag, args.param)
    span = report(read_timeline(args.bag))
    if args.run:
        print('CPU seconds a node: ' + ', '.join(f'{name} {seconds:.1f}' for name, seconds in cpu.items())
              + f' (of {span * len(os.sched_getaffinity(0)):.0f} on {len(os.sched_getaffinity(0))} cores)')
    if args.headless:
        if args.threads > 0:
            limit_threads(args.threads)
        wall = headless_seconds(args.bag)
        print(f'over DDS / headless: {span / wall:.2f} (aim at most {AIM})')
    return 0


if __name__ == '__main__':
    sys.exit(main())
