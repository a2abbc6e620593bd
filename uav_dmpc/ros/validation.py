"""Every incoming plan is checked before any core code sees it; what fails is dropped and counted.

A message on /uav{i}/predicted_trajectory is taken only if it is of this run (run_id: not a
replayed bag, not a stale or foreign swarm), is UAV i's (uav_id), has the run's shape (N_p + 1
states, N_p inputs) and dt, finite numbers, slacks >= 0, a known status, a tick within a window of the one
the receiver expects, and is the first for its (UAV, tick). A dropped message never reaches
the solver, the metrics or the record; the receiver counts it per sender and reason, logs it
rate-limited, and reports the counts when it finishes.
"""
from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass, field
from enum import IntEnum
from typing import Any, NamedTuple

import numpy as np

from ..core.config import SLACK_KINDS, SwarmConfig
from ..core.plan import STATUS_NAMES

# A receiver takes ticks within this many of the one it expects: a slow agent's queue stays
# inside it (5 s at dt = 0.2 s), a tick of 10**9 from a foreign or broken publisher does not.
TICK_WINDOW = 25


class DropKind(IntEnum):
    """Why a message was dropped: uav_dmpc_msgs/DropCount's KIND_* (AgentStatus.drops carries them)."""

    OTHER = 0
    RUN_ID = 1
    CONFIG = 2
    STAMP = 3
    UAV_ID = 4
    SHAPE = 5
    DT = 6
    NOT_FINITE = 7
    STATUS = 8
    LEADER_TICK = 9
    SLACK = 10
    TICK = 11
    DUPLICATE = 12
    TYPE = 13
    COMMAND = 14

    @property
    def label(self) -> str:
        """The name the summaries use: 'not-finite', 'uav_id', ..."""
        return 'not-finite' if self is DropKind.NOT_FINITE else self.name.lower()


class Problem(NamedTuple):
    """Why a message is dropped: its kind (counted) and a sentence (logged)."""

    kind: DropKind
    reason: str


def _finite(points: Iterable[Any]) -> bool:
    if isinstance(points, np.ndarray):       # read from its bytes (ros.cdr): (n, 3)
        return bool(np.isfinite(points).all())
    return all(math.isfinite(p.x) and math.isfinite(p.y) and math.isfinite(p.z) for p in points)


def run_problem(msg: Any, run_id: int) -> Problem | None:
    """Why a message with a run_id (a plan, metrics, a status) is not of the run ``run_id``, or None."""
    if int(msg.run_id) != run_id:
        return Problem(DropKind.RUN_ID, f'run_id {msg.run_id:#x} of another run (this run is {run_id:#x})')
    return None


PLAN_TEXT_BYTES = 4096    # what a plan's strings (frame id, solver status) may take: their texts are ~20-400 bytes


def plan_bytes_problem(size: int, cfg: SwarmConfig) -> Problem | None:
    """A serialized PredictedTrajectory longer than any of this run's can be: dropped before it is decoded.

    Decoding builds a Python object per point: a flood of 500-point plans kept a slow day's recorder
    so busy that its queue overflowed and lost the run's own plans. CDR: 3 x 8 bytes a point, 4 a
    late neighbour, about 200 for the fixed fields, and PLAN_TEXT_BYTES for the strings.
    """
    n = cfg.horizon
    most = 24 * (2 * (n + 1) + n) + 4 * (len(cfg.uavs) + 1) + 200 + PLAN_TEXT_BYTES
    if size > most:
        return Problem(DropKind.SHAPE, f'{size} bytes, more than a plan of this run can have ({most})')
    return None


def plan_problem(msg: Any, cfg: SwarmConfig, uav_id: int, ticks: tuple[int, int],
                 run_id: int = 0) -> Problem | None:
    """Why a PredictedTrajectory on UAV ``uav_id``'s topic must be dropped, or None if it may be used.

    ``ticks``: the window [first, last] of ticks the receiver can use now.
    """
    foreign = run_problem(msg, run_id)
    if foreign:
        return foreign
    n = cfg.horizon
    if int(msg.uav_id) != uav_id:
        return Problem(DropKind.UAV_ID, f'uav_id {msg.uav_id} on the topic of UAV {uav_id}')
    if len(msg.positions) != n + 1 or len(msg.velocities) != n + 1 or len(msg.accelerations) != n:
        return Problem(DropKind.SHAPE, f'{len(msg.positions)} positions, {len(msg.velocities)} velocities, '
                       f'{len(msg.accelerations)} accelerations (the run has {n + 1}, {n + 1}, {n})')
    if not msg.dt == cfg.dt:
        return Problem(DropKind.DT, f'dt {msg.dt} (the run has {cfg.dt})')
    if not (_finite(msg.positions) and _finite(msg.velocities) and _finite(msg.accelerations)):
        return Problem(DropKind.NOT_FINITE, 'a state or input that is not finite')
    if int(msg.status) not in STATUS_NAMES:
        return Problem(DropKind.STATUS, f'unknown status {msg.status}')
    slack = [float(getattr(msg, f'slack_{kind}', 0.0)) for kind in SLACK_KINDS]
    if not all(math.isfinite(x) for x in slack):
        return Problem(DropKind.NOT_FINITE, 'a slack that is not finite')
    if min(slack) < 0:
        return Problem(DropKind.SLACK, f'a negative slack {min(slack)} (slacks are >= 0)')
    d = getattr(msg, 'disturbance_estimate', None)
    if d is not None and not all(math.isfinite(float(x)) for x in (d.x, d.y, d.z)):
        return Problem(DropKind.NOT_FINITE, 'a disturbance estimate that is not finite')
    if int(msg.leader_tick) > int(msg.tick):   # the relay scheme's leader estimate cannot come from the future
        return Problem(DropKind.LEADER_TICK, f'leader_tick {msg.leader_tick} after the plan\'s tick {msg.tick}')
    if int(msg.leader_tick) >= 0 and not all(math.isfinite(float(x)) for x in msg.leader_state):
        return Problem(DropKind.NOT_FINITE, 'a leader state that is not finite')
    first, last = ticks
    if not first <= int(msg.tick) <= last:
        return Problem(DropKind.TICK, f'tick {msg.tick} outside [{first}, {last}]')
    return None


@dataclass
class Drops:
    """The messages a node dropped: sender -> kind -> count."""

    counts: dict[str, Counter[DropKind]] = field(default_factory=dict)

    def add(self, sender: str, kind: DropKind) -> None:
        self.counts.setdefault(sender, Counter())[kind] += 1

    @property
    def total(self) -> int:
        return sum(sum(c.values()) for c in self.counts.values())

    def items(self) -> list[tuple[str, DropKind, int]]:
        """(sender, kind, count), sorted: what AgentStatus.drops carries."""
        return [(sender, kind, n) for sender, c in sorted(self.counts.items()) for kind, n in sorted(c.items())]

    def summary(self) -> str:
        return drops_summary(self.items())


def drops_summary(items: Iterable[tuple[str, DropKind, int]]) -> str:
    """'dropped 3 invalid messages (/uav3/predicted_trajectory: 2 tick, 1 uav_id)', or '' for none."""
    by_sender: dict[str, list[tuple[str, int]]] = {}
    for sender, kind, n in items:
        by_sender.setdefault(sender, []).append((DropKind(kind).label, n))
    total = sum(n for parts in by_sender.values() for _, n in parts)
    if not total:
        return ''
    parts = [f'{sender}: ' + ', '.join(f'{n} {label}' for label, n in sorted(kinds))
             for sender, kinds in sorted(by_sender.items())]
    return f'dropped {total} invalid messages ({"; ".join(parts)})'
