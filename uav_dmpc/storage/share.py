"""Files the packages install under share/: configurations, the Fast DDS profile, .msg definitions.

A colcon install puts them in <prefix>/share/<package>/ and registers the package in the
ament index (AMENT_PREFIX_PATH); the venv of `make setup` puts them in sys.prefix/share; a
source checkout has them beside the code. They are looked up in that order.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

from ..core.errors import ConfigError

SOURCE_TREE = Path(__file__).resolve().parent.parent.parent
# share/<package>/<first part> in an install corresponds to these folders of the source tree
_SOURCE_FOLDERS = {'uav_dmpc': SOURCE_TREE, 'uav_dmpc_msgs': SOURCE_TREE / 'msg_defs'}


def share_dirs(package: str) -> list[Path]:
    """The share folders of ``package`` that exist, most specific first (ament index, prefix, source)."""
    out = []
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if prefix and (Path(prefix) / 'share' / 'ament_index' / 'resource_index' / 'packages' / package).exists():
            out.append(Path(prefix) / 'share' / package)
    out.append(Path(sys.prefix) / 'share' / package)
    if package in _SOURCE_FOLDERS:
        out.append(_SOURCE_FOLDERS[package])
    seen: list[Path] = []
    for d in out:
        if d.is_dir() and d not in seen:
            seen.append(d)
    return seen


def share_file(package: str, relative: str) -> Path | None:
    """The first installed (or source) copy of share/<package>/<relative>, or None."""
    for d in share_dirs(package):
        if (d / relative).exists():
            return d / relative
    return None


def find_config(name: str | Path) -> Path:
    """A configuration path as given, or else a bare name from the installed configurations.

    ``paper.yaml`` or ``scenarios/scenario2.yaml`` resolve to share/uav_dmpc/config/.
    """
    path = Path(name)
    if path.exists():
        if path.is_dir():
            raise ConfigError(path, None, 'is a directory, not a configuration file')
        return path
    relative = path.as_posix()
    if not path.is_absolute():
        for candidate in (relative, f'config/{relative}'):
            found = share_file('uav_dmpc', candidate)
            if found is not None and found.is_file():
                return found
    looked = ', '.join(str(d / 'config') for d in share_dirs('uav_dmpc'))
    raise ConfigError(path, None, f'no such file (nor in the installed configurations: {looked or "none found"})')
