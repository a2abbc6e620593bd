"""Removing the Fast DDS shared-memory files that no live process owns.

A process that is killed, and sometimes one that closes its participant while a peer
closes the same port, leaves /dev/shm/fastrtps_* behind. As `fastdds shm clean` does
(not installable here), a segment or port is a zombie when its lock file (_el or _sl)
can be locked; a file without a lock file is one when no process maps or holds it open.
Files younger than ``min_age`` seconds are left alone: a peer may be creating them.
"""
from __future__ import annotations

import fcntl
import os
import re
import time
from pathlib import Path

SHM = Path('/dev/shm')
_LOCK = re.compile(r'^(fastrtps_(?:port\d{1,5}|[0-9a-z]{16}))_(el|sl)$')
_FILE = re.compile(r'^(?:sem\.)?(fastrtps_(?:port\d{1,5}|[0-9a-z]{16}))(?:_el|_sl|_mutex)?$')


def _locked(path: Path) -> bool:
    try:
        with open(path, 'ab') as fd:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        return False
    except OSError:
        return True


def _in_use() -> set[str]:
    """Names of /dev/shm files some process maps or holds open."""
    names = set()
    for pid in filter(str.isdigit, os.listdir('/proc')):
        try:
            for line in Path(f'/proc/{pid}/maps').read_text().splitlines():
                if '/dev/shm/' in line:
                    names.add(line.rsplit('/dev/shm/', 1)[1].split()[0])
            for fd in os.listdir(f'/proc/{pid}/fd'):
                target = os.readlink(f'/proc/{pid}/fd/{fd}')
                if target.startswith('/dev/shm/'):
                    names.add(target[len('/dev/shm/'):])
        except OSError:
            continue
    return names


def clean_zombies(shm: Path = SHM, min_age: float = 1.0, young: list[str] | None = None) -> list[str]:
    """Delete zombie Fast DDS files in ``shm``; returns the names deleted.

    Groups that would be zombies but were modified less than ``min_age`` ago are kept and,
    when ``young`` is a list, their names are appended to it (call again once they aged).
    """
    try:
        files = os.listdir(shm)
    except FileNotFoundError:
        return []
    now = time.time()
    groups: dict[str, list[str]] = {}
    for name in files:
        m = _FILE.match(name)
        if m:
            groups.setdefault(m.group(1), []).append(name)
    used: set[str] | None = None
    removed = []
    for names in groups.values():
        try:
            fresh = any(now - (shm / n).stat().st_mtime < min_age for n in names)
        except FileNotFoundError:
            continue
        locks = [n for n in names if _LOCK.match(n)]
        if locks:
            zombie = not any(_locked(shm / n) for n in locks)
        else:
            used = _in_use() if used is None else used
            zombie = not any(n in used for n in names)
        if zombie and fresh:
            if young is not None:
                young.extend(names)
            continue
        if zombie:
            for n in names:
                try:
                    (shm / n).unlink()
                    removed.append(n)
                except OSError:
                    pass
    return removed


def clean_after_exit(min_age: float = 1.0) -> list[str]:
    """After this run's processes are gone: remove their zombies, waiting once for fresh ones to age."""
    young: list[str] = []
    removed = clean_zombies(min_age=min_age, young=young)
    if young:
        time.sleep(min_age)
        removed += clean_zombies(min_age=min_age)
    return removed
