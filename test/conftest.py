"""Test-session set-up: an isolated DDS domain per session, localhost discovery only; two hosts for network tests."""
import os
import shutil
import subprocess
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


def _netns_available():
    if os.geteuid() != 0 or shutil.which('ip') is None:
        return 'needs root and iproute2 (ip netns)'
    probe = subprocess.run(['ip', 'netns', 'add', f'uavdmpc-probe{os.getpid()}'], capture_output=True, text=True)
    if probe.returncode:
        return f'ip netns is not permitted here: {probe.stderr.strip()}'
    subprocess.run(['ip', 'netns', 'del', f'uavdmpc-probe{os.getpid()}'], check=True)
    return None


@pytest.fixture
def two_hosts():
    """Two network namespaces joined by a veth pair, multicast routed: two hosts on one LAN."""
    why = _netns_available()
    if why:
        pytest.skip(why)
    tag = os.getpid() % 10000
    a, b = f'uavdmpc-a{tag}', f'uavdmpc-b{tag}'
    net = f'10.{200 + tag % 50}.{tag // 50 % 250}'
    steps = [['ip', 'netns', 'add', a], ['ip', 'netns', 'add', b],
             ['ip', 'link', 'add', f'ua{tag}', 'type', 'veth', 'peer', 'name', f'ub{tag}'],
             ['ip', 'link', 'set', f'ua{tag}', 'netns', a], ['ip', 'link', 'set', f'ub{tag}', 'netns', b],
             ['ip', '-n', a, 'addr', 'add', f'{net}.1/24', 'dev', f'ua{tag}'],
             ['ip', '-n', b, 'addr', 'add', f'{net}.2/24', 'dev', f'ub{tag}']]
    for ns, dev in ((a, f'ua{tag}'), (b, f'ub{tag}')):
        steps += [['ip', '-n', ns, 'link', 'set', 'lo', 'up'], ['ip', '-n', ns, 'link', 'set', dev, 'up'],
                  ['ip', '-n', ns, 'route', 'add', '224.0.0.0/4', 'dev', dev]]
    try:
        for step in steps:
            subprocess.run(step, check=True, capture_output=True)
        yield a, b
    finally:
        for ns in (a, b):
            subprocess.run(['ip', 'netns', 'del', ns], capture_output=True)
