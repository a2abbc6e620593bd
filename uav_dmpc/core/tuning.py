"""The lambda study of Section 5.3.

The smallest obstacle weight lambda_{i,1} that keeps E3 = 1 over a whole run, found by
bisection; each probe is a full in-process simulation.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .config import SwarmConfig
from .simulator import Simulator, TickCallback
from .summary import HEADLINE_METRICS

REFERENCE_WEIGHT = 100.0


@dataclass(frozen=True)
class Probe:
    weight: float
    min_safety: float
    metrics: dict[str, tuple[float, float]]    # name -> (min, mean) over the run

    @property
    def safe(self) -> bool:
        return self.min_safety >= 1.0


def probe(cfg: SwarmConfig, weight: float, ticks: int | None = None, on_tick: TickCallback | None = None) -> Probe:
    """One simulation at lambda = ``weight``: min E3 and the (min, mean) of the headline metrics."""
    result = Simulator(cfg.with_overrides(obstacle_weight=weight, ticks=ticks)).run(on_tick=on_tick)
    values = list(result.metrics.values())
    stats = {name: (min(getattr(v, name) for v in values), float(np.mean([getattr(v, name) for v in values])))
             for name in HEADLINE_METRICS}
    return Probe(weight, stats['safety'][0], stats)


def bisect(cfg: SwarmConfig, low: float, high: float, resolution: float, ticks: int | None = None,
           log: Callable[[str], None] = print,
           progress: Callable[[str, int], TickCallback] | None = None) -> tuple[float | None, dict[float, Probe]]:
    """The smallest safe lambda in [low, high] to ``resolution``, each probe one simulation of ``cfg``.

    ``progress(label, ticks)`` gives each probe's on_tick (a tool's live progress line).
    """
    total = cfg.ticks if ticks is None else ticks
    count = [0]

    def at(w: float) -> Probe:
        count[0] += 1
        return probe(cfg, w, ticks, progress(f'probe {count[0]}, lambda {w:g}', total) if progress else None)
    return bisect_probes(at, low, high, resolution, log)


def bisect_probes(probe_at: Callable[[float], Probe], low: float, high: float, resolution: float,
                  log: Callable[[str], None] = print) -> tuple[float | None, dict[float, Probe]]:
    """The smallest lambda in [low, high], to ``resolution``, whose probe is safe; safety assumed monotone in lambda.

    ``probe_at(w)`` flies lambda = w: one run (``probe``) or every run of a campaign (launch.campaign).
    """
    probes: dict[float, Probe] = {}

    def run(w: float) -> Probe:
        if w not in probes:
            probes[w] = probe_at(w)
            log(f'  lambda {w:8.3f}: min E3 {probes[w].min_safety:.4f} ({"safe" if probes[w].safe else "unsafe"})')
        return probes[w]

    if not run(high).safe:
        return None, probes
    if run(low).safe:
        return low, probes
    while high - low > resolution:
        mid = 0.5 * (low + high)
        if resolution >= 1:
            mid = float(round(mid))
            if mid in (low, high):
                break
        if run(mid).safe:
            high = mid
        else:
            low = mid
    return high, probes
