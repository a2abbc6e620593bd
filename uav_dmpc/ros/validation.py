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
from typing import Any

from ..core.config import SLACK_KINDS, SwarmConfig
from ..core.plan import STATUS_NAMES

# A receiver takes ticks within this many of the one it expects: a slow agent's queue stays
# inside it (5 s at dt = 0.2 s), a tick of 10**9 from a foreign or broken publisher does not.
TICK_WINDOW = 25


def _finite(points: Iterable[Any]) -> bool:
    return all(math.isfinite(p.x) and math.isfinite(p.y) and math.isfinite(p.z) for p in points)


def run_problem(msg: Any, run_id: int) -> str | None:
    """Why a message with a run_id (a plan, metrics, a status) is not of the run ``run_id``, or None."""
    if int(msg.run_id) != run_id:
        return f'run_id {msg.run_id:#x} of another run (this run is {run_id:#x})'
    return None


def plan_problem(msg: Any, cfg: SwarmConfig, uav_id: int, ticks: tuple[int, int], run_id: int = 0) -> str | None:
    """Why a PredictedTrajectory on UAV ``uav_id``'s topic must be dropped, or None if it may be used.

    ``ticks``: the window [first, last] of ticks the receiver can use now.
    """
    foreign = run_problem(msg, run_id)
    if foreign:
        return foreign
    n = cfg.horizon
    if int(msg.uav_id) != uav_id:
        return f'uav_id {msg.uav_id} on the topic of UAV {uav_id}'
    if len(msg.positions) != n + 1 or len(msg.velocities) != n + 1 or len(msg.accelerations) != n:
        return (f'{len(msg.positions)} positions, {len(msg.velocities)} velocities, {len(msg.accelerations)} '
                f'accelerations (the run has {n + 1}, {n + 1}, {n})')
    if not msg.dt == cfg.dt:
        return f'dt {msg.dt} (the run has {cfg.dt})'
    if not (_finite(msg.positions) and _finite(msg.velocities) and _finite(msg.accelerations)):
        return 'a state or input that is not finite'
    if int(msg.status) not in STATUS_NAMES:
        return f'unknown status {msg.status}'
    slack = [float(getattr(msg, f'slack_{kind}', 0.0)) for kind in SLACK_KINDS]
    if not all(math.isfinite(x) for x in slack):
        return 'a slack that is not finite'
    if min(slack) < 0:
        return f'a negative slack {min(slack)} (slacks are >= 0)'
    d = getattr(msg, 'disturbance_estimate', None)
    if d is not None and not all(math.isfinite(float(x)) for x in (d.x, d.y, d.z)):
        return 'a disturbance estimate that is not finite'
    if int(msg.leader_tick) > int(msg.tick):   # the relay scheme's leader estimate cannot come from the future
        return f'leader_tick {msg.leader_tick} after the plan\'s tick {msg.tick}'
    if int(msg.leader_tick) >= 0 and not all(math.isfinite(float(x)) for x in msg.leader_state):
        return 'a leader state that is not finite'
    first, last = ticks
    if not first <= int(msg.tick) <= last:
        return f'tick {msg.tick} outside [{first}, {last}]'
    return None


@dataclass
class Drops:
    """The messages a node dropped: sender -> reason -> count."""

    counts: dict[str, Counter[str]] = field(default_factory=dict)

    def add(self, sender: str, reason: str) -> None:
        self.counts.setdefault(sender, Counter())[_kind(reason)] += 1

    @property
    def total(self) -> int:
        return sum(sum(c.values()) for c in self.counts.values())

    def summary(self) -> str:
        """'dropped 3 invalid messages (/uav3/predicted_trajectory: 2 tick, 1 uav_id)' or ''."""
        if not self.total:
            return ''
        parts = [f'{sender}: ' + ', '.join(f'{n} {kind}' for kind, n in sorted(c.items()))
                 for sender, c in sorted(self.counts.items())]
        return f'dropped {self.total} invalid messages ({"; ".join(parts)})'


def _kind(reason: str) -> str:
    """The reason's category (its first word, or the field it is about) for the counts."""
    for kind in ('run_id', 'configuration', 'stamped', 'uav_id', 'positions', 'dt', 'finite', 'status', 'leader_tick',
                 'slack', 'tick', 'duplicate'):
        if kind in reason:
            return {'positions': 'shape', 'finite': 'not-finite', 'configuration': 'config',
                    'stamped': 'stamp'}.get(kind, kind)
    return 'other'
