"""The DDS environment every uav_dmpc process runs in (set before rclpy starts)."""
from __future__ import annotations

import os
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


def apply_dds_environment(domain_id: int | None = None) -> None:
    """Set the defaults in this process (call before rclpy.init)."""
    os.environ.update(dds_environment(domain_id=domain_id))
