"""Which UAVs of a run are still alive, as one node sees them.

A UAV is behind when the node waits for its plan of a tick (others have sent theirs, or the
node needs it to go on). A UAV behind for the silence limit without sending a plan (killed,
frozen, cut off) is lost from the tick it was first behind on; the node goes on without it:
an agent re-plans with the rest of N_i, the leader's tick barrier and the metrics stop waiting
for it. The clock runs from when a UAV fell behind, and a plan from it stops the clock: while
the --rate max barrier waits for one lost UAV every UAV is silent, but only that one is behind;
and the slowest agent of each tick is behind but never silent for long. Each node decides
alone, from the clock it is given, and a node that was itself paused restarts the clocks.

A UAV whose process ended (its supervisor says so: ``died``) is lost as soon as it is behind,
without waiting out the silence limit. That is what lets --rate max wait long for a UAV that
is only slow (``silence_limit``): there, losing a live UAV would make a different run.
"""
from __future__ import annotations

from collections.abc import Iterable

from .config import SwarmConfig


def silence_limit(cfg: SwarmConfig, rate: str) -> float:
    """Seconds behind after which a UAV that did not die is lost: the clock's timeout in real time.

    At --rate max there is no clock to keep, only the simulator's result to equal: a UAV that is
    merely slow (a loaded machine, a solve that takes seconds) is waited for run.stall_timeout.
    """
    return cfg.neighbour_timeout if rate == 'realtime' else cfg.stall_timeout


class Liveness:
    def __init__(self, ids: Iterable[int], timeout: float) -> None:
        self.ids = tuple(ids)
        self.timeout = timeout
        self.behind_since: dict[int, tuple[float, int]] = {}   # uav -> (when, tick) it fell behind
        self.lost: dict[int, int] = {}                          # uav -> the tick from which it is lost
        self.events: list[tuple[int, int, str, str]] = []       # (tick, uav, 'lost' | 'rejoined', why)
        self.dead: dict[int, str] = {}                          # uav -> how its process ended (its supervisor)
        self._last_look: float | None = None

    def heard(self, uav: int) -> None:
        """A plan from ``uav``: it is making progress, its clock stops."""
        self.behind_since.pop(uav, None)

    def died(self, uav: int, how: str) -> bool:
        """``uav``'s process ended (``how``: 'exit code 3'): lost once it is behind, not after the silence limit.

        Its last plans may still arrive after the news (they travel on other topics): the UAV is
        lost from the first tick it is behind on, not now. False: not one this node waits for.
        """
        if uav not in self.ids or uav in self.lost:
            return False
        self.dead[uav] = how
        return True

    def why(self, uav: int) -> str:
        """Why ``uav`` was lost, for a log line: 'its process died (exit code 3)' or 'silent for more than 1 s'."""
        how = self.dead.get(uav)
        return f'its process died ({how})' if how is not None else f'silent for more than {self.timeout:g} s'

    def newly_lost(self, now: float, behind: Iterable[int], tick: int) -> list[int]:
        """Update with the UAVs behind now (waiting on their plan of ``tick``); the ones lost by it."""
        late = set(behind)
        paused = self._last_look is not None and now - self._last_look > self.timeout / 2
        self._last_look = now
        if paused:
            # this node did not run for a while (frozen, starved): it cannot tell who was silent
            # meanwhile, and the plans that came in the pause are still queued: every clock restarts
            self.behind_since.clear()
            if not any(i in late for i in self.dead):
                return []
        if not late and not self.behind_since:      # every plan in: no clock to start or stop
            return []
        for i in list(self.behind_since):
            if i not in late:
                del self.behind_since[i]
        out = []
        for i in self.ids:
            if i in late and i not in self.lost:
                since, first_tick = self.behind_since.setdefault(i, (now, tick))
                if i in self.dead or now - since > self.timeout:
                    self.lost[i] = first_tick
                    self.events.append((first_tick, i, 'lost', f'behind, {self.why(i)}'))
                    out.append(i)
        return out

    def rejoin(self, uav: int, tick: int) -> bool:
        """A plan of ``tick`` from a lost UAV: it is back (a link that recovered, a respawned agent)."""
        if self.lost.pop(uav, None) is None:
            return False
        self.dead.pop(uav, None)    # a respawned process: it may die again
        self.events.append((tick, uav, 'rejoined', 'its plans arrive again'))
        return True

    def unknown(self, uavs: Iterable[int], tick: int) -> None:
        """A node that starts mid-run (respawned) knows nothing of ``uavs``: lost until heard, no event."""
        for i in uavs:
            self.lost[i] = tick

    def alive(self) -> tuple[int, ...]:
        return tuple(i for i in self.ids if i not in self.lost)

    @property
    def alive_count(self) -> int:
        """len(alive()) or less, in O(1): the ids less the lost (one lost outside the ids only lowers it)."""
        return len(self.ids) - len(self.lost)

    def summary(self) -> str:
        """'lost uav4 from tick 20, uav7 from tick 31' (those still lost) and the rejoins, or ''."""
        parts = []
        if self.lost:
            parts.append('lost ' + ', '.join(f'uav{i} from tick {k}' for i, k in sorted(self.lost.items())))
        back = [f'uav{i} at tick {k}' for k, i, what, _ in self.events if what == 'rejoined']
        if back:
            parts.append('rejoined ' + ', '.join(back))
        return '; '.join(parts)
