"""The DDS environment every uav_dmpc process runs in (set before rclpy starts)."""
from __future__ import annotations

import ctypes
import os
import signal
import sys
from collections.abc import Mapping

from ..storage.share import share_file


def dds_environment(env: Mapping[str, str] | None = None, domain_id: int | None = None) -> dict[str, str]:
    """A copy of ``env`` with the defaults uav_dmpc needs; what the user set is kept.

    - ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST: never multicast discovery onto the LAN.
    - FASTRTPS_DEFAULT_PROFILES_FILE: the fast-discovery profile config/fastdds.xml.
    - ROS_DOMAIN_ID: ``domain_id`` when given (else as set, else ROS' default 0).
    """
    out = dict(os.environ if env is None else env)
    out.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    profile = share_file('uav_dmpc', 'config/fastdds.xml')
    if profile:
        out.setdefault('FASTRTPS_DEFAULT_PROFILES_FILE', str(profile))
    if domain_id is not None:
        out['ROS_DOMAIN_ID'] = str(int(domain_id))
    out.setdefault('PYTHONUNBUFFERED', '1')
    return out


SUPERVISOR_PID = 'UAV_DMPC_SUPERVISOR_PID'   # set by bringup for the processes it starts
_PR_SET_PDEATHSIG = 1


# The signal on which a node writes every thread's Python stack to its log (faulthandler, in C: it
# answers while a call blocks holding the GIL): bringup sends it to a node it is about to kill as hung.
STACKS_SIGNAL = signal.SIGUSR1


def dump_stacks_on_signal() -> None:
    """Write every thread's stack to stderr (the node's log under bringup) on STACKS_SIGNAL."""
    import faulthandler
    faulthandler.register(STACKS_SIGNAL, all_threads=True)


def exit_with_supervisor() -> None:
    """Have the kernel send this process SIGTERM when its supervisor dies, even by SIGKILL.

    For a node bringup started (SUPERVISOR_PID set): a node never flies on unsupervised.
    SIGTERM is rclpy's clean stop, so the node still writes what it owes (CSVs, bag).
    """
    parent = os.environ.get(SUPERVISOR_PID)
    if not parent or not sys.platform.startswith('linux'):
        return
    libc = ctypes.CDLL(None, use_errno=True)
    libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    if os.getppid() != int(parent):   # the supervisor died before the request was made
        os.kill(os.getpid(), signal.SIGTERM)


def apply_dds_environment(domain_id: int | None = None) -> None:
    """Set the defaults in this process (call before rclpy.init)."""
    os.environ.update(dds_environment(domain_id=domain_id))
