"""The DDS environment every uav_dmpc process runs in (set before rclpy starts)."""
import os
from pathlib import Path

FASTDDS_PROFILE = Path(__file__).resolve().parent.parent.parent / 'config' / 'fastdds.xml'


def dds_environment(env=None, domain_id=None):
    """A copy of ``env`` with the defaults uav_dmpc needs; what the user set is kept.

    - ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST: never multicast discovery onto the LAN.
    - FASTRTPS_DEFAULT_PROFILES_FILE: the fast-discovery profile in config/fastdds.xml.
    - ROS_DOMAIN_ID: ``domain_id`` when given (else as set, else ROS' default 0).
    """
    out = dict(os.environ if env is None else env)
    out.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    profile = _installed_profile()
    if profile:
        out.setdefault('FASTRTPS_DEFAULT_PROFILES_FILE', str(profile))
    if domain_id is not None:
        out['ROS_DOMAIN_ID'] = str(int(domain_id))
    out.setdefault('PYTHONUNBUFFERED', '1')
    return out


def _installed_profile():
    if FASTDDS_PROFILE.exists():
        return FASTDDS_PROFILE
    try:   # a colcon install: share/uav_dmpc/config/fastdds.xml
        from ament_index_python.packages import get_package_share_directory
        p = Path(get_package_share_directory('uav_dmpc')) / 'config' / 'fastdds.xml'
        return p if p.exists() else None
    except Exception:   # noqa: BLE001 - no ament index: run without the profile
        return None


def apply_dds_environment(domain_id=None):
    """Set the defaults in this process (call before rclpy.init)."""
    os.environ.update(dds_environment(domain_id=domain_id))
