"""Test-session set-up: an isolated DDS domain per session, localhost discovery only."""
import os
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from helpers.domains import allocate_domain_id, release_test_domains  # noqa: E402 - after the path set-up above
from helpers.runs import stop_started  # noqa: E402


def pytest_configure(config):
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    if 'UAV_DMPC_TEST_DOMAIN' not in os.environ:
        os.environ['UAV_DMPC_TEST_DOMAIN'] = str(allocate_domain_id(keep=True))
    os.environ['ROS_DOMAIN_ID'] = os.environ['UAV_DMPC_TEST_DOMAIN']


@pytest.fixture
def domain_factory():
    """Extra, distinct domain ids for tests that need more than one DDS domain."""
    return allocate_domain_id


@pytest.fixture(scope='session')
def repo():
    return REPO


@pytest.fixture(autouse=True)
def no_run_left_behind():
    """A swarm a test started never outlives it (its domain id goes back to the pool)."""
    yield
    stop_started()
    release_test_domains()
