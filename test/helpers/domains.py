"""ROS_DOMAIN_IDs for tests: each run gets one no other live process on this machine holds."""
import fcntl
import os
from pathlib import Path

MAX_DOMAIN_ID = 232   # the largest ROS_DOMAIN_ID Fast DDS maps to valid UDP ports on Linux
_SESSION = []         # the session's own domain: held until the session ends
_TEST = []            # the domains of the running test: back to the pool when it ends (release_test_domains)


def allocate_domain_id(keep=False):
    """A ROS_DOMAIN_ID no other live process on this machine holds (flock on /tmp files).

    The search starts at a place drawn from the pid, so parallel sessions rarely collide, and wraps
    around all of 1..232. ``keep``: hold it for the whole session (otherwise until the test ends).
    """
    lock_dir = Path('/tmp/uav_dmpc_domains')
    lock_dir.mkdir(exist_ok=True)
    first = os.getpid() % MAX_DOMAIN_ID
    for n in range(MAX_DOMAIN_ID):
        domain = 1 + (first + n) % MAX_DOMAIN_ID
        f = open(lock_dir / f'{domain}.lock', 'w')
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            f.close()
            continue
        (_SESSION if keep else _TEST).append(f)
        return domain
    raise RuntimeError(f'no free ROS_DOMAIN_ID in 1..{MAX_DOMAIN_ID}')


def release_test_domains():
    """The running test's domains back to the pool (its processes are stopped by then)."""
    while _TEST:
        _TEST.pop().close()
