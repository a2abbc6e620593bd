"""How far the scheme holds when the vehicles are not its model: the table of docs/robustness.md.

Scenario 1 (config/paper.yaml, 200 ticks = 40 s) flown in-process by the simulator under one
plant imperfection at a time: gust std (0, 0.1, 0.3, 0.5 m/s^2, correlation 2 s), odometry
noise (0, 0.05, 0.1 m on the position, the same in m/s on the velocity), actuator lag (0, 0.1,
0.3 s). Each setting is flown with every seed (the plant's gusts and noise; a lag alone is
deterministic), in parallel over the cores. The ideal plant, flown in the same run, is the
baseline.

For each setting it prints, as the worst over its seeds: the min obstacle distance and min
inter-UAV distance of the true states, min E3, E1,2 at 40 s (and its ratio to the baseline),
the fallback count and the largest constraint (14c)-(14f) violation with its constraint.

    python bench/robustness.py [--seeds 0 1 2] [--ticks 200] [--jobs 2]
"""
import argparse
import dataclasses
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
from uav_dmpc.cli import Progress  # noqa: E402
from uav_dmpc.core.checks import check_rows  # noqa: E402
from uav_dmpc.core.config import PlantModel, load_config  # noqa: E402
from uav_dmpc.core.simulator import Simulator  # noqa: E402

SWEEPS = (
    ('ideal (baseline)', {}),
    ('gusts 0.1 m/s^2', {'disturbance_std': 0.1}),
    ('gusts 0.3 m/s^2', {'disturbance_std': 0.3}),
    ('gusts 0.5 m/s^2', {'disturbance_std': 0.5}),
    ('noise 0.05 m', {'position_std': 0.05, 'velocity_std': 0.05}),
    ('noise 0.1 m', {'position_std': 0.1, 'velocity_std': 0.1}),
    ('lag 0.1 s', {'model': 'lag', 'actuator_lag': 0.1}),
    ('lag 0.3 s', {'model': 'lag', 'actuator_lag': 0.3}),
)


def fly(job):
    """One run: (setting name, seed) -> its figures."""
    name, changes, seed, ticks = job
    cfg = load_config(REPO / 'config' / 'paper.yaml').with_overrides(ticks=ticks)
    cfg = dataclasses.replace(cfg, plant=PlantModel(**changes, seed=seed))
    start = time.perf_counter()
    result = Simulator(cfg).run()
    report = check_rows(cfg, result.record.sorted_trajectories())
    metrics = [result.metrics[k] for k in sorted(result.metrics)]
    return {'name': name, 'seed': seed, 'min_obstacle': report.min_obstacle, 'min_inter': report.min_inter_uav,
            'min_e3': min(m.safety for m in metrics), 'e12': metrics[-1].position_matching,
            'fallbacks': report.fallbacks, 'violation': max(report.worst.values()),
            'violated': max(report.worst, key=lambda c: report.worst[c]) if max(report.worst.values()) > 1e-6 else '',
            'wall': time.perf_counter() - start}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--seeds', type=int, nargs='+', default=[0, 1, 2])
    ap.add_argument('--ticks', type=int, default=200)
    ap.add_argument('--jobs', type=int, default=os.cpu_count() or 1)
    ns = ap.parse_args()
    jobs = [(name, changes, seed, ns.ticks) for name, changes in SWEEPS
            for seed in (ns.seeds if changes.keys() - {'model', 'actuator_lag'} else ns.seeds[:1])]
    start = time.perf_counter()
    progress = Progress()
    runs = []
    with ProcessPoolExecutor(ns.jobs) as pool:
        for n, r in enumerate(pool.map(fly, jobs)):
            runs.append(r)
            progress.update(f'{n + 1}/{len(jobs)} runs flown ({r["name"]})')
    progress.end()
    cfg = load_config(REPO / 'config' / 'paper.yaml')
    base = next(r for r in runs if r['name'] == SWEEPS[0][0])
    print(f'scenario 1, {ns.ticks} ticks, seeds {ns.seeds}; d_o,saf {cfg.safety.obstacle_distance} m, '
          f'd_c,saf {cfg.safety.inter_uav_distance} m, E3 = 1 needs obstacle >= '
          f'{0.5 * (cfg.safety.obstacle_distance + cfg.safety.detection_range):g} m (eq. 21)')
    print(f'{"plant":18} {"runs":>4} {"min obst m":>10} {"min inter m":>11} {"min E3":>7} {"E1,2 40 s":>9} '
          f'{"/ ideal":>7} {"fallbacks":>9} {"(14c-f) viol.":>13}  worst constraint')
    for name, _ in SWEEPS:
        mine = [r for r in runs if r['name'] == name]
        e12 = min(r['e12'] for r in mine)
        print(f'{name:18} {len(mine):>4} {min(r["min_obstacle"] for r in mine):>10.3f} '
              f'{min(r["min_inter"] for r in mine):>11.3f} {min(r["min_e3"] for r in mine):>7.4f} {e12:>9.4f} '
              f'{e12 / base["e12"]:>7.3f} {max(r["fallbacks"] for r in mine):>9d} '
              f'{max(r["violation"] for r in mine):>13.2e}  '
              f'{max(mine, key=lambda r: r["violation"])["violated"] or "-"}')
    print(f'{len(runs)} runs in {time.perf_counter() - start:.1f} s over {ns.jobs} processes '
          f'({sum(r["wall"] for r in runs) / len(runs):.2f} s a run)')


if __name__ == '__main__':
    main()
