"""Checks of a flown run against the constraints (14c)-(14f) and the safety distances."""
from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from .config import SwarmConfig
from .records import TrajectoryRow
from .scene import Scene


@dataclass(frozen=True)
class ConstraintReport:
    worst: dict[str, float]  # constraint name -> largest violation (0 = satisfied)
    min_inter_uav: float     # m, tracking UAVs and leader, every pair
    min_neighbour: float     # m, the pairs (14f) constrains
    min_obstacle: float      # m, horizontal, tracking UAVs
    fallbacks: int

    def ok(self, tolerance: float = 1e-6) -> bool:
        return all(v <= tolerance for v in self.worst.values())


CONSTRAINTS = ('speed (14c)', 'height (14d)', 'input (14e)', 'inter-UAV (14f)')


def tick_margins(cfg: SwarmConfig, rows: Iterable[TrajectoryRow]) -> dict[int, tuple[float, dict[str, float]]]:
    """Per tick: t and the smallest margin of each of (14c)-(14f) over the tracking UAVs (< 0: violated).

    The inter-UAV margin is over the pairs (14f) constrains (the graph's edges); NaN at a tick with none.
    """
    lim, saf = cfg.limits, cfg.safety
    by_tick: dict[int, list[TrajectoryRow]] = defaultdict(list)
    for r in rows:
        if r.uav:
            by_tick[r.tick].append(r)
    out: dict[int, tuple[float, dict[str, float]]] = {}
    for tick in sorted(by_tick):
        uavs = by_tick[tick]
        speeds = [float(np.linalg.norm([r.vx, r.vy, r.vz])) for r in uavs]
        pos = {r.uav: np.array([r.px, r.py, r.pz]) for r in uavs}
        pairs = [float(np.linalg.norm(pos[i] - pos[j])) for i, j in cfg.graph.edges if i in pos and j in pos]
        out[tick] = (uavs[0].t, {
            'speed (14c)': min(min(v - lim.speed_min, lim.speed_max - v) for v in speeds),
            'height (14d)': min(min(r.pz - lim.height_min, lim.height_max - r.pz) for r in uavs),
            'input (14e)': min(min(c - lim.input_min, lim.input_max - c) for r in uavs for c in (r.ux, r.uy, r.uz)),
            'inter-UAV (14f)': min(pairs) - saf.inter_uav_distance if pairs else float('nan')})
    return out


def check_rows(cfg: SwarmConfig, rows: Iterable[TrajectoryRow]) -> ConstraintReport:
    """Check the trajectory rows of a run (the leader's rows count for distances only)."""
    rows = list(rows)
    margins = [m for _, m in tick_margins(cfg, rows).values()]
    worst = {k: max(0.0, -min((m[k] for m in margins if not np.isnan(m[k])), default=0.0)) for k in CONSTRAINTS}
    by_tick: dict[int, dict[int, TrajectoryRow]] = defaultdict(dict)
    for r in rows:
        by_tick[r.tick][r.uav] = r
    fallbacks = sum(r.uav != 0 and r.status == 'fallback' for r in rows)
    min_all = min_nb = min_obs = float('inf')
    scene = cfg.scene()       # the obstacles as they were at each tick (scripted commands, moving ones)
    for tick, uavs in sorted(by_tick.items()):
        pos = {i: np.array([r.px, r.py, r.pz]) for i, r in uavs.items()}
        ids = sorted(pos)
        for a in range(len(ids)):
            for b in range(a + 1, len(ids)):
                d = float(np.linalg.norm(pos[ids[a]] - pos[ids[b]]))
                min_all = min(min_all, d)
                if ids[a] and ids[b] and ids[b] in cfg.graph.neighbours(ids[a]):
                    min_nb = min(min_nb, d)
        centres, radii = _obstacles_at(scene, tick)
        for i in ids:
            if i and len(centres):
                min_obs = min(min_obs, float(np.min(np.linalg.norm(centres - pos[i][:2], axis=1) - radii)))
    return ConstraintReport(worst, min_all, min_nb, min_obs, fallbacks)


def _obstacles_at(scene: Scene, tick: int) -> tuple[np.ndarray, np.ndarray]:
    """The obstacles' centres (No, 2) and radii at ``tick``: the distance that counts is to their surfaces."""
    scene.at(tick)
    return scene.obstacle_positions(tick)[:, 0], scene.radii


SAFE_SET = ('speed', 'height', 'inter_uav', 'obstacle')   # the bands (14c), (14d) and the distances d_c,saf, d_o,saf


def ticks_outside(cfg: SwarmConfig, rows: Iterable[TrajectoryRow], tolerance: float = 1e-6) -> dict[str, set[int]]:
    """Per constraint of SAFE_SET: the ticks at which a tracking UAV's state was outside it (any pair, any obstacle)."""
    lim, saf = cfg.limits, cfg.safety
    by_tick: dict[int, list[TrajectoryRow]] = defaultdict(list)
    for r in rows:
        if r.uav:
            by_tick[r.tick].append(r)
    out: dict[str, set[int]] = {k: set() for k in SAFE_SET}
    scene = cfg.scene()
    for tick, uavs in sorted(by_tick.items()):
        p = np.array([[r.px, r.py, r.pz] for r in uavs])
        v = np.linalg.norm([[r.vx, r.vy, r.vz] for r in uavs], axis=1)
        gaps = np.linalg.norm(p[:, None] - p[None], axis=2)
        np.fill_diagonal(gaps, np.inf)
        centres, radii = _obstacles_at(scene, tick)
        obstacle = np.linalg.norm(p[:, None, :2] - centres[None], axis=2) - radii if len(centres) else np.inf
        for kind, bad in (('speed', ((v < lim.speed_min - tolerance) | (v > lim.speed_max + tolerance)).any()),
                          ('height', ((p[:, 2] < lim.height_min - tolerance) |
                                      (p[:, 2] > lim.height_max + tolerance)).any()),
                          ('inter_uav', np.min(gaps) < saf.inter_uav_distance - tolerance),
                          ('obstacle', np.min(obstacle) < saf.obstacle_distance - tolerance)):
            if bad:
                out[kind].add(tick)
    return out
