"""Test-wide settings: DDS stays on loopback, and each test run has its own ROS domain."""

from __future__ import annotations

import os
import random

import pytest


def pytest_configure(config: pytest.Config) -> None:
    if 'install' not in os.environ.get('AMENT_PREFIX_PATH', ''):
        raise pytest.UsageError('Run the tests through scripts/run_tests.sh (it builds and sources the workspace).')
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
    if 'ASR_TEST_DOMAIN_ID' not in os.environ:
        os.environ['ASR_TEST_DOMAIN_ID'] = str(random.SystemRandom().randint(1, 100))
    os.environ['ROS_DOMAIN_ID'] = os.environ['ASR_TEST_DOMAIN_ID']
