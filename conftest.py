"""Test-wide settings: DDS stays on loopback, each test run (each pytest-xdist worker of it) has its own ROS
domain, and Table I's test scenes are held out (every process the tests start refuses them)."""

from __future__ import annotations

import collections
import os
import random

import pytest

WORKERS_AT_MOST = 4  # a run takes domains base .. base + 3 (4 to 99, never the default 0)
# The files that take longest (minutes of a worker each, measured on 2 cores), longest first: the two workers start
# on them, so the short files fill the end and neither worker waits long for the other. Only the order of the run
# depends on this list (scripts/run_tests.sh keeps pytest-xdist from reordering the files by their test count).
LONGEST_FIRST = ('test_user_scenes.py', 'test_loop_commands.py', 'test_scale_out.py', 'test_policy_comparison.py',
                 'test_closed_loop_faults.py', 'test_episodes_in_a_row.py', 'test_closed_loop.py',
                 'test_ground_episodes.py', 'test_two_hosts.py', 'test_select_command.py', 'test_late_start.py',
                 'test_sim_bridge.py', 'test_replay.py')


def pytest_configure(config: pytest.Config) -> None:
    if 'install' not in os.environ.get('AMENT_PREFIX_PATH', ''):
        raise pytest.UsageError('Run the tests through scripts/run_tests.sh (it builds and sources the workspace).')
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ['ASR_HOLD_OUT_TEST_SCENES'] = '1'  # builtin_scenes.HOLD_OUT_VARIABLE, without importing open3d here
    os.environ.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
    if 'ASR_TEST_DOMAIN_ID' not in os.environ:  # set once by the controller, inherited by the workers
        os.environ['ASR_TEST_DOMAIN_ID'] = str(random.SystemRandom().randint(1, 24) * WORKERS_AT_MOST)
    worker = os.environ.get('PYTEST_XDIST_WORKER', 'gw0')  # gw0, gw1, ...: each worker on a domain of its own
    offset = int(worker[2:])
    if offset >= WORKERS_AT_MOST:
        raise pytest.UsageError(f'At most {WORKERS_AT_MOST} pytest-xdist workers: each needs a ROS domain of its own.')
    os.environ['ROS_DOMAIN_ID'] = str(int(os.environ['ASR_TEST_DOMAIN_ID']) + offset)


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """The files of LONGEST_FIRST in its order, then the others by their number of tests, most first (what
    pytest-xdist's own reordering does); a file's tests keep their order."""
    rank = {name: index for index, name in enumerate(LONGEST_FIRST)}
    tests = collections.Counter(item.path for item in items)
    items.sort(key=lambda item: (rank.get(item.path.name, len(rank)), -tests[item.path]))
