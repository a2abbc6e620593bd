"""ROS_DOMAIN_IDs for tests: each run gets one no other live process on this machine holds."""
import fcntl
import os
from pathlib import Path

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
