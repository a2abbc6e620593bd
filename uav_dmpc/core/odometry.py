"""What a UAV takes as its state x_i(k) from the odometry its vehicle reports.

A vehicle in lockstep with the ticks (the built-in world) reports its state stamped with
each tick's time: that one is x_i(k) exactly. Any other vehicle reports at its own rate: the
report nearest the tick is moved to the tick's time with eq. (1) under the command the
vehicle is flying (zero-order hold), if it is at most ``max_age`` from the tick. Older
odometry is stale: the agent then flies on its own prediction x*(1|k-1) and says so,
never on a state it does not have.
"""
from __future__ import annotations

from collections import deque
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from .model import step

EXACT_NS = 1_000   # stamps within 1 us of the tick's time are the tick's


class OdometryBuffer:
    def __init__(self, max_age: float, keep: int = 64) -> None:
        self.max_age_ns = round(max_age * 1e9)
        self._reports: deque[tuple[int, np.ndarray]] = deque(maxlen=keep)   # (stamp ns, x), in arrival order
        self._added = 0       # reports added so far: report n is at index n - (added - len) while kept
        # newest_tick's last answer: (epoch, step, reports added then, the tick and the number of its report,
        # or None: none of them was on the grid)
        self._newest: tuple[int, int, int, tuple[int, int] | None] | None = None

    def add(self, stamp_ns: int, state: ArrayLike) -> None:
        self._reports.append((int(stamp_ns), np.array(state, dtype=float)))
        self._added += 1

    def __bool__(self) -> bool:
        return bool(self._reports)

    @property
    def newest_ns(self) -> int:
        """The stamp of the newest report (0 if none)."""
        return max((s for s, _ in self._reports), default=0)

    def newest_tick(self, epoch_ns: int, step_ns: int) -> int:
        """The newest tick k with a report stamped at epoch + k step (a lockstep world's), -1 if none.

        A report off that grid is not this run's world's: another run's world on the same topic
        (two runs side by side on one domain) stamps its ticks from its own epoch.
        """
        reports, first = self._reports, self._added - len(self._reports)   # the number of the oldest kept
        best: tuple[int, int] | None = None      # (tick, the number of its report)
        start = first
        last = self._newest
        # asked at every report's arrival: only the reports since the last answer are looked at, while the
        # report that gave it is still kept (it is the newest of the older ones), or none of them was on the grid
        if last is not None and last[:2] == (epoch_ns, step_ns) and (last[3] is None or last[3][1] >= first):
            best, start = last[3], max(last[2], first)
        for n in range(start, self._added):
            s = reports[n - first][0]
            k = round((s - epoch_ns) / step_ns)
            if abs(s - (epoch_ns + k * step_ns)) <= EXACT_NS and (best is None or k > best[0]):
                best = (k, n)
        self._newest = (epoch_ns, step_ns, self._added, best)
        return -1 if best is None else best[0]

    def exact(self, t_ns: int) -> np.ndarray | None:
        """The report stamped at ``t_ns`` (a lockstep vehicle's state at that tick), if it came."""
        for stamp, x in reversed(self._reports):
            if abs(stamp - t_ns) <= EXACT_NS:
                return x
        return None

    def estimate(self, t_ns: int, command: ArrayLike,
                 fly: Callable[[np.ndarray, float], np.ndarray] | None = None) -> tuple[np.ndarray, float] | None:
        """X at ``t_ns`` and the age (s) of the report it comes from; None if every report is stale.

        The report nearest ``t_ns`` is flown to it with eq. (1) under ``command`` (a report a
        little after the tick is flown back), or with ``fly(x, seconds)``, the agent's own
        prediction model (TrackingAgent.fly); none within ``max_age`` means no estimate.
        """
        if not self._reports:
            return None
        stamp, x = min(self._reports, key=lambda r: abs(r[0] - t_ns))
        gap = t_ns - stamp
        if abs(gap) > self.max_age_ns:
            return None
        if abs(gap) <= EXACT_NS:
            return x.copy(), 0.0
        if fly is not None:
            return fly(x, gap * 1e-9), gap * 1e-9
        return step(x, np.asarray(command, dtype=float), gap * 1e-9), gap * 1e-9
