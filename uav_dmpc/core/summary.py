"""The end-of-run summary printed by the simulator and by bringup."""
from __future__ import annotations

import numpy as np

from .checks import check_rows
from .config import SLACK_KINDS, SwarmConfig
from .records import RunRecord, TrajectoryRow

HEADLINE_METRICS = ('velocity_consistency', 'position_matching', 'communication_equilibrium', 'safety')
SLACK_REPORTED = 1e-6   # m or m/s: a plan with a larger slack used it (below: the solver's round-off)


SLACK_UNITS = {'speed': 'm/s', 'height': 'm', 'inter_uav': 'm', 'obstacle': 'm'}


def solve_time_stats(rows: list[TrajectoryRow]) -> tuple[float, float, float, float, int] | None:
    """Median, p95, p99 and max of the tracking UAVs' per-tick solve times (s), and their count."""
    t = np.array([r.solve_time for r in rows if r.uav != 0], dtype=float)
    if not t.size:
        return None
    p95, p99 = np.percentile(t, [95, 99])
    return float(np.median(t)), float(p95), float(p99), float(t.max()), int(t.size)


def slack_stats(rows: list[TrajectoryRow]) -> tuple[int, dict[str, float]]:
    """The UAV-ticks that planned with any slack, and the largest slack per constraint kind (Plan.slack)."""
    slacks = np.array([r.slack for r in rows if r.uav != 0], dtype=float).reshape(-1, len(SLACK_KINDS))
    used = int((slacks > SLACK_REPORTED).any(axis=1).sum())
    return used, {k: float(v) for k, v in zip(SLACK_KINDS, slacks.max(axis=0, initial=0.0), strict=True)}


def format_summary(cfg: SwarmConfig, record: RunRecord, title: str, wall_time: float | None = None) -> str:
    traj = record.trajectories
    metrics = record.sorted_metrics()
    report = check_rows(cfg, traj)
    lines = [f'{title}: {cfg.source}', f'  ticks 0..{metrics[-1].tick if metrics else "-"}, '
             f'{len(cfg.uavs)} tracking UAVs, {len(cfg.obstacles)} obstacles, lambda = {cfg.obstacle_weight:g}'
             + (f', {len(cfg.commands)} scripted commands' if cfg.commands else '')]
    status = 'all hold' if report.ok() else 'VIOLATED'
    lines.append(f'  constraints (14c)-(14f): {status} ' + ', '.join(
        f'{k} {v:.2e}' for k, v in report.worst.items()))
    lines.append(f'  min distance: inter-UAV {report.min_inter_uav:.3f} m (neighbours {report.min_neighbour:.3f} m, '
                 f'd_c,saf {cfg.safety.inter_uav_distance:g}), obstacle {report.min_obstacle:.3f} m '
                 f'(E3 = 1 needs >= {0.5 * (cfg.safety.obstacle_distance + cfg.safety.detection_range):g})')
    lines.append(f'  fallback plans: {report.fallbacks}')
    if metrics:
        last = metrics[-1]
        lines.append('  final metrics: ' + ', '.join(f'{k} {getattr(last, k):.4f}' for k in HEADLINE_METRICS))
        lines.append(f'  min safety E3 over the run: {min(m.safety for m in metrics):.4f}')
    used, largest = slack_stats(traj)
    lines.append(f'  slack ({cfg.constraints.mode} constraints): {used} UAV-ticks with slack; largest ' + ', '.join(
        f'{k} {v:.3g} {SLACK_UNITS[k]}' for k, v in largest.items()))
    if cfg.estimation.disturbance and traj:
        tracking = [r for r in traj if r.uav]
        worst = max(tracking, key=lambda r: float(np.linalg.norm(r.disturbance)))
        final = [r for r in tracking if r.tick == max(x.tick for x in tracking)]
        mean = np.mean([r.disturbance for r in final], axis=0)
        lines.append(f'  disturbance estimate: largest |d^| {np.linalg.norm(worst.disturbance):.3f} m/s^2 (UAV '
                     f'{worst.uav}, tick {worst.tick}); mean at the end [{", ".join(f"{x:.3f}" for x in mean)}] m/s^2')
    stats = solve_time_stats(traj)
    if stats:
        lines.append(f'  solve time per UAV-tick: median {stats[0] * 1e3:.3f} ms, p95 {stats[1] * 1e3:.3f} ms, '
                     f'p99 {stats[2] * 1e3:.3f} ms, max {stats[3] * 1e3:.3f} ms ({stats[4]} solves)')
    if wall_time is not None:
        lines.append(f'  wall time: {wall_time:.2f} s')
    return '\n'.join(lines)
