"""The robot and the workstation on two hosts: the bridge and the recorder in one network namespace, mapping,
skeleton and policy in another, joined by a veth pair, as two_hosts_robot.launch.yaml and
two_hosts_workstation.launch.yaml run them on two machines.

The link has link-local addresses (169.254.77.1 and .2) that exist only in these two
namespaces, with no route out of them, so nothing leaves this machine. DDS discovers across
it with ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET and one domain id; Fast DDS's shared-memory
transport is switched off (FASTDDS_BUILTIN_TRANSPORTS=UDPv4) so that every sample between the
halves crosses the link, and the lossy link's loss and delay act on it. The episode must be the one
the headless runner takes, which test_closed_loop.py shows is the one-host episode.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent / 'support'))
from loop import PATIENT, SMALL, command_words, half_argv, positions, read_bag  # noqa: E402
from processes import start, stop, wait_for_text  # noqa: E402

BUDGET = 12
EPISODE = [*SMALL, f'sim_bridge:frame_budget:={BUDGET}']
ROBOT_ADDRESS, WORKSTATION_ADDRESS = '169.254.77.1', '169.254.77.2'
LOSS, DELAY = 0.02, 0.02  # the share of frames lost and the seconds each takes, each way
# The settings docs/dds.md gives for a lossy link (the ROS 2 DDS tuning guide's): a datagram that lost an IP fragment
# holds the reassembly buffer for 3 s instead of 30, and the buffer is larger. Without them the robot's
# recorder missed 4 of the 6 graphs under 2 % loss, and reliable DDS sent the link 1.1 M frames instead of 19 k.
LOSSY_LINK_SYSCTLS = {'net/ipv4/ipfrag_time': 3, 'net/ipv4/ipfrag_high_thresh': 134217728}
ROBOT_NODES, WORKSTATION_NODES = ('sim_bridge', 'episode_recorder'), ('mapping', 'skeleton', 'policy')


class Link(NamedTuple):
    robot: str  # namespace names; each holds one end of the veth pair, named as its namespace
    workstation: str


def _ip(*words: str) -> None:
    subprocess.run(['ip', *words], check=True, capture_output=True, text=True, timeout=30)


@contextmanager
def namespaces() -> Iterator[Link]:
    """Two new network namespaces, deleted afterwards; skipped with the reason where they are not permitted."""
    names = Link(f'asr{os.getpid() % 100000}r', f'asr{os.getpid() % 100000}w')
    try:
        _ip('netns', 'add', names.robot)
    except (OSError, subprocess.CalledProcessError) as exc:
        pytest.skip(f'network namespaces are not permitted here ({getattr(exc, "stderr", exc)!s})')
    try:
        _ip('netns', 'add', names.workstation)
        yield names
    finally:
        for name in names:
            subprocess.run(['ip', 'netns', 'del', name], capture_output=True, timeout=30, check=False)


def _address(names: Link) -> None:
    """The link-local addresses on each namespace's end of the link (named as its namespace), and multicast."""
    for name, address in ((names.robot, ROBOT_ADDRESS), (names.workstation, WORKSTATION_ADDRESS)):
        inside = ('-n', name)
        _ip(*inside, 'link', 'set', 'lo', 'up')
        _ip(*inside, 'addr', 'add', f'{address}/24', 'dev', name)
        _ip(*inside, 'link', 'set', name, 'up', 'multicast', 'on')
        _ip(*inside, 'route', 'add', '224.0.0.0/4', 'dev', name)  # DDS discovery's multicast, on the link only


@pytest.fixture
def link():
    """Two network namespaces joined by a veth pair."""
    with namespaces() as names:
        _ip('link', 'add', names.robot, 'netns', names.robot, 'type', 'veth', 'peer', 'name', names.workstation,
            'netns', names.workstation)
        _address(names)
        yield names


@pytest.fixture
def lossy_link(tmp_path: Path):
    """Two network namespaces joined by a link that loses 2 % of the frames each way and delays each by 20 ms:
    two TAP devices and a user-space process between them (test/support/lossy_link.py), as this VM's kernel has
    no sch_netem for ``tc netem``."""
    if not Path('/dev/net/tun').exists():
        pytest.skip('/dev/net/tun does not exist: no TAP devices for the lossy link')
    with namespaces() as names:
        wire = start([sys.executable, str(Path(__file__).parent / 'support' / 'lossy_link.py'), '--loss',
                      str(LOSS), '--delay', str(DELAY), *names], log=tmp_path / 'link.log')
        try:
            wait_for_text(wire, 'ready', timeout=30)
            for name in names:
                _ip('link', 'set', name, 'netns', name)
                for key, value in LOSSY_LINK_SYSCTLS.items():  # per namespace, as per machine
                    subprocess.run(['ip', 'netns', 'exec', name, 'sh', '-c', f'echo {value} > /proc/sys/{key}'],
                                   check=True, capture_output=True, timeout=30)
            _address(names)
            yield names, wire
        finally:
            stop(wire, signal.SIGTERM, timeout=30)


def sent_bytes(namespace: str) -> int:
    """Bytes the namespace's end of the link has sent."""
    out = subprocess.run(['ip', '-n', namespace, '-j', '-s', 'link', 'show', 'dev', namespace], check=True,
                         capture_output=True, text=True, timeout=30).stdout
    return int(json.loads(out)[0]['stats64']['tx']['bytes'])


def two_host_episode(link: Link, tmp_path: Path) -> tuple[subprocess.CompletedProcess, dict]:
    """The episode with the robot's half in one namespace and the workstation's in the other; its bag."""
    env = {**os.environ, 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET', 'FASTDDS_BUILTIN_TRANSPORTS': 'UDPv4'}
    bag = tmp_path / 'episode'
    robot = start(['ip', 'netns', 'exec', link.robot,
                   *half_argv('two_hosts_robot.launch.yaml', [*EPISODE, f'episode_recorder:output:={bag}'],
                              nodes=ROBOT_NODES)],
                  log=tmp_path / 'robot.log', env=env)
    try:
        workstation = subprocess.run(
            ['ip', 'netns', 'exec', link.workstation,
             *half_argv('two_hosts_workstation.launch.yaml', [*EPISODE, *PATIENT], nodes=WORKSTATION_NODES)],
            env=env, capture_output=True, text=True, timeout=1200, check=False)
    finally:
        robot_exit = stop(robot, timeout=60)
    assert robot_exit == 0, robot.output()[-3000:]
    return workstation, read_bag(bag)


def headless_positions(tmp_path: Path) -> np.ndarray:
    bag = tmp_path / 'headless'
    result = subprocess.run(['asr_headless', *command_words(*EPISODE), '--budget', str(BUDGET), '--output', str(bag)],
                            capture_output=True, text=True, timeout=1200, check=False)
    assert result.returncode == 0, result.stderr[-3000:]
    return positions(read_bag(bag))


def assert_complete(topics: dict) -> None:
    """Every frame of the budget and every decision is in the bag."""
    status = topics['/episode_status'][-1]
    assert status.frames_used == BUDGET and len(topics['/camera_pose']) == BUDGET
    steps = [r.step_id for r in topics['/decision_record']]
    assert steps == list(range(1, len(steps) + 1)) and len(topics['/graph']) >= len(steps) > 0


@pytest.mark.netns
@pytest.mark.slow
def test_an_episode_split_across_two_hosts_is_the_one_host_episode(link: Link, tmp_path: Path) -> None:
    workstation, topics = two_host_episode(link, tmp_path)
    assert workstation.returncode == 0, workstation.stdout[-3000:]
    assert 'frame budget' in workstation.stdout
    assert_complete(topics)
    frames = sum(len(m.data) for topic in ('/rgb/image_raw', '/depth_to_rgb/image_raw') for m in topics[topic])
    assert sent_bytes(link.robot) > frames  # the frames crossed the link, not shared memory
    alone = headless_positions(tmp_path)
    difference = np.abs(positions(topics) - alone).max()
    print(f'two hosts: {BUDGET} frames, largest position difference to the one-host episode {difference:.3g} m')
    assert difference < 1e-9


@pytest.mark.netns
@pytest.mark.slow
def test_with_loss_and_delay_on_the_link_the_episode_finishes_with_its_bag_complete(lossy_link,
                                                                                   tmp_path: Path) -> None:
    names, wire = lossy_link
    started = time.monotonic()
    workstation, topics = two_host_episode(names, tmp_path)
    seconds = time.monotonic() - started
    assert workstation.returncode == 0, workstation.stdout[-3000:]
    assert_complete(topics)
    stop(wire, signal.SIGTERM, timeout=30)
    counts = json.loads(wire.output().strip().splitlines()[-1])
    assert counts['dropped'] > 0 and counts['forwarded'] > 0  # the link did lose frames
    difference = np.abs(positions(topics) - headless_positions(tmp_path)).max()
    print(f'{LOSS:.0%} loss, {DELAY * 1000:.0f} ms delay: {BUDGET} frames in {seconds:.0f} s, '
          f"{counts['dropped']} of {counts['dropped'] + counts['forwarded']} link frames lost, largest position "
          f'difference to the one-host episode {difference:.3g} m')
    assert difference < 1e-9  # reliable DDS sent again what was lost
