"""Test-session set-up: an isolated DDS domain per session, localhost discovery only."""
import fcntl
import os
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
_LOCKS = []   # keep the domain lock files open for the whole session


def allocate_domain_id():
    """A ROS_DOMAIN_ID no other live process on this machine holds (flock on /tmp files)."""
    lock_dir = Path('/tmp/uav_dmpc_domains')
    lock_dir.mkdir(exist_ok=True)
    for domain in range(1 + os.getpid() % 50, 101):
        f = open(lock_dir / f'{domain}.lock', 'w')
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            f.close()
            continue
        _LOCKS.append(f)
        return domain
    raise RuntimeError('no free ROS_DOMAIN_ID in 1..100')


def pytest_configure(config):
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    if 'UAV_DMPC_TEST_DOMAIN' not in os.environ:
        os.environ['UAV_DMPC_TEST_DOMAIN'] = str(allocate_domain_id())
    os.environ['ROS_DOMAIN_ID'] = os.environ['UAV_DMPC_TEST_DOMAIN']


@pytest.fixture
def domain_factory():
    """Extra, distinct domain ids for tests that need more than one DDS domain."""
    return allocate_domain_id


@pytest.fixture(scope='session')
def repo():
    return REPO


@pytest.fixture
def venv_python():
    return sys.executable
