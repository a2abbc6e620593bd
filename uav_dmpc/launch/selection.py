"""Which of a run's nodes this host starts: ``bringup --only SELECTION`` (one run over several machines).

SELECTION is a comma-separated list of node names and UAV ranges: ``uav1-5``,
``uav6-10,leader,metrics,recorder,world``, ``uav3,uav7``. Every host is given the same
run (configuration, options, ``--run-id``) and its own part; together the parts must
start every node once, which no single host can check, so each host checks its own part
against the run's nodes and the READY handshake (over DDS) checks the whole.
"""
from __future__ import annotations

import re
from collections.abc import Iterable, Sequence

from ..core.errors import InputError

_RANGE = re.compile(r'uav(\d+)(?:-(?:uav)?(\d+))?$')


def run_node_names(uavs: Iterable[int], world: bool, recorder: bool, foxglove: bool) -> list[str]:
    """The node names of a whole run, in bringup's start order."""
    return [*(['recorder'] if recorder else []), *(['foxglove'] if foxglove else []), 'metrics',
            *(['world'] if world else []), *(f'uav{i}' for i in uavs), 'leader']


def parse_selection(text: str, known: Sequence[str]) -> frozenset[str]:
    """The node names SELECTION picks from ``known`` (run_node_names); InputError naming the first bad item."""
    ids = [int(n[3:]) for n in known if n.startswith('uav')]
    picked: set[str] = set()
    items = [item.strip() for item in text.split(',')]
    if not text.strip() or any(not item for item in items):
        raise InputError(f'--only takes node names and UAV ranges separated by commas (e.g. uav1-5,leader), '
                         f'got {text!r}')
    for item in items:
        match = _RANGE.match(item)
        if match:
            first = int(match.group(1))
            last = int(match.group(2) or first)
            wanted = [f'uav{i}' for i in range(first, last + 1)]
            missing = [w for w in wanted if w not in known]
            if last < first or missing:
                raise InputError(f'--only: {item} names UAVs this run does not have (its UAVs are '
                                 f'uav{ids[0]}-{ids[-1]})' if ids else f'--only: {item}: this run has no UAVs')
            picked.update(wanted)
        elif item in known:
            picked.add(item)
        else:
            others = ', '.join(n for n in known if not n.startswith('uav'))
            raise InputError(f'--only: {item!r} is not a node of this run ({others} or uavI-J)')
    return frozenset(picked)
