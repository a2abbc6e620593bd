"""Checks of a flown run against the constraints (14c)-(14f) and the safety distances."""
from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from .config import SwarmConfig
from .records import TrajectoryRow


@dataclass(frozen=True)
class ConstraintReport:
    worst: dict[str, float]  # constraint name -> largest violation (0 = satisfied)
    min_inter_uav: float     # m, tracking UAVs and leader, every pair
    min_neighbour: float     # m, the pairs (14f) constrains
    min_obstacle: float      # m, horizontal, tracking UAVs
    fallbacks: int

    def ok(self, tolerance: float = 1e-6) -> bool:
        return all(v <= tolerance for v in self.worst.values())


def check_rows(cfg: SwarmConfig, rows: Iterable[TrajectoryRow]) -> ConstraintReport:
    """Check the trajectory rows of a run (the leader's rows count for distances only)."""
    lim, saf = cfg.limits, cfg.safety
    worst = dict.fromkeys(('speed (14c)', 'height (14d)', 'input (14e)', 'inter-UAV (14f)'), 0.0)
    by_tick: dict[int, dict[int, TrajectoryRow]] = defaultdict(dict)
    fallbacks = 0
    for r in rows:
        by_tick[r.tick][r.uav] = r
        if r.uav == 0:
            continue
        fallbacks += r.status == 'fallback'
        speed = float(np.linalg.norm([r.vx, r.vy, r.vz]))
        worst['speed (14c)'] = max(worst['speed (14c)'], lim.speed_min - speed, speed - lim.speed_max)
        worst['height (14d)'] = max(worst['height (14d)'], lim.height_min - r.pz, r.pz - lim.height_max)
        for c in (r.ux, r.uy, r.uz):
            worst['input (14e)'] = max(worst['input (14e)'], lim.input_min - c, c - lim.input_max)
    min_all = min_nb = min_obs = float('inf')
    for uavs in by_tick.values():
        pos = {i: np.array([r.px, r.py, r.pz]) for i, r in uavs.items()}
        ids = sorted(pos)
        for a in range(len(ids)):
            for b in range(a + 1, len(ids)):
                d = float(np.linalg.norm(pos[ids[a]] - pos[ids[b]]))
                min_all = min(min_all, d)
                if ids[a] and ids[b] and ids[b] in cfg.graph.neighbours(ids[a]):
                    min_nb = min(min_nb, d)
        for i in ids:
            if i and len(cfg.obstacles):
                min_obs = min(min_obs, float(np.min(np.linalg.norm(cfg.obstacles - pos[i][:2], axis=1))))
    worst['inter-UAV (14f)'] = max(0.0, saf.inter_uav_distance - min_nb)
    worst = {k: max(v, 0.0) for k, v in worst.items()}
    return ConstraintReport(worst, min_all, min_nb, min_obs, fallbacks)
