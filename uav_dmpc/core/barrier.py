"""A tick barrier: what each UAV of a set sent per tick, and whether a tick is in.

The leader's --rate max barrier (every live agent's plan of tick k-1 before tick k), the metrics'
scoring (every live UAV's plan of a tick before it is scored) and the world's lockstep (every
live vehicle's command) are the same rule: a tick is in once every UAV still alive has sent its
item of it, and who is alive is core.liveness' decision on the clock it is given. The nodes
adapt messages to it; the simulator and the tests drive it with no ROS.
"""
from __future__ import annotations

from typing import Generic, TypeVar

from .liveness import Liveness

T = TypeVar('T')


class TickBarrier(Generic[T]):
    def __init__(self, liveness: Liveness) -> None:
        self.liveness = liveness
        self.items: dict[int, dict[int, T]] = {}   # tick -> {uav: what it sent}
        self.newest = -1                            # the newest tick any UAV sent an item of

    def add(self, tick: int, uav: int, item: T) -> bool:
        """UAV ``uav``'s item of ``tick``; False (and nothing changes) for a second one of the same tick."""
        got = self.items.setdefault(tick, {})
        if uav in got:
            return False
        got[uav] = item
        self.newest = max(self.newest, tick)
        self.liveness.heard(uav)      # a late item is slow, not lost
        return True

    def has(self, tick: int, uav: int) -> bool:
        return uav in self.items.get(tick, {})

    def behind(self, tick: int) -> list[int]:
        """The live UAVs whose item of ``tick`` has not come."""
        got = self.items.get(tick, {})
        return [i for i in self.liveness.alive() if i not in got]

    def complete(self, tick: int) -> bool:
        """Every live UAV's item of ``tick`` is in."""
        # asked at every item's arrival: fewer items than live UAVs settle it without a look at each UAV
        if len(self.items.get(tick, ())) < self.liveness.alive_count:
            return False
        return not self.behind(tick)

    def lose_behind(self, now: float, tick: int) -> list[int]:
        """Those behind on ``tick`` that core.liveness now takes for lost (dead, or silent for its limit)."""
        return self.liveness.newly_lost(now, self.behind(tick), tick)

    def pending(self) -> list[int]:
        """The ticks held, oldest first."""
        return sorted(self.items)

    def take(self, tick: int) -> dict[int, T]:
        """The items of ``tick``, no longer held."""
        return self.items.pop(tick, {})
