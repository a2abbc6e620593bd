"""How far the scheme holds when the vehicles are not its model: the tables of docs/robustness.md.

Scenario 1 (config/paper.yaml, 200 ticks = 40 s) flown in-process by the simulator under one
plant imperfection at a time: gust std (0, 0.1, 0.3, 0.5 m/s^2, correlation 2 s), odometry
noise (0, 0.05, 0.1 m on the position, the same in m/s on the velocity), actuator lag (0, 0.1,
0.3 s); and from the bad starts of issue 16 (hovering below the speed band, inside d_o,saf,
outside the height band, over the speed band, two UAVs closer than d_c,saf). Each setting is
flown with every seed (the plant's gusts and noise; a lag or a start alone is deterministic),
with mpc.constraints hard (the paper's problem) and soft (the default), in parallel over the
cores. The ideal plant, flown in the same run, is the baseline.

For each setting and mode it prints, as the worst over its seeds (true states): the min
obstacle and inter-UAV distances, min E3, E1,2 at the end and its ratio to the baseline, the
fallback count, how far the speed and height bands were left, the ticks at which any UAV was
outside each constraint (speed, height, d_c,saf, d_o,saf), the largest slack per kind, and
the p99 and max solve time with the same-run baseline's median beside them.

    python bench/robustness.py [--seeds 0 1 2] [--ticks 200] [--jobs 2]
"""
import argparse
import dataclasses
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
from uav_dmpc.cli.common import Progress  # noqa: E402
from uav_dmpc.core.checks import check_rows, ticks_outside  # noqa: E402
from uav_dmpc.core.config import SLACK_KINDS, PlantModel, load_config  # noqa: E402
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
HOVER = 'hover'
STARTS = (   # --initial-state overrides of test_engage.py's bad starts
    ('start: all hovering', HOVER),
    ('start: in d_o,saf', {3: [23.0, 10.5, 1.8, 0.0, 0.0, 0.0]}),
    ('start: 0.4 m high', {5: [-2.0, 15.0, 2.9, 2.5, 0.0, 0.0]}),
    ('start: 0.5 m low', {6: [-2.0, -15.0, 1.0, 2.5, 0.0, 0.0]}),
    ('start: 5 m/s', {7: [-6.0, 20.0, 1.8, 5.0, 0.0, 0.0]}),
    ('start: 0.8 m apart', {1: [6.0, 5.0, 1.8, 2.5, 0.0, 0.0], 3: [6.0, 5.8, 1.8, 2.5, 0.0, 0.0]}),
)
MODES = ('hard', 'soft')
TOL = 1e-6


def solve_figures(solves):
    """The median, p99 and max of a run's solve times (s), as every sweep of these benches prints them."""
    return {'median': float(np.median(solves)), 'p99': float(np.percentile(solves, 99)), 'max': float(solves.max())}


def sweep_args():
    """--seeds, --ticks, --jobs: the command line of the simulator sweeps (this bench, vehicle_models.py)."""
    ap = argparse.ArgumentParser()
    ap.add_argument('--seeds', type=int, nargs='+', default=[0, 1, 2])
    ap.add_argument('--ticks', type=int, default=200)
    ap.add_argument('--jobs', type=int, default=os.cpu_count() or 1)
    return ap.parse_args()


def fly_all(fly, jobs, workers, label):
    """``fly`` over ``jobs`` on ``workers`` processes, in order, with a progress line naming each run (``label``)."""
    progress = Progress()
    runs = []
    with ProcessPoolExecutor(workers) as pool:
        for n, r in enumerate(pool.map(fly, jobs)):
            runs.append(r)
            progress.update(f'{n + 1}/{len(jobs)} runs flown ({label(r)})')
    progress.end()
    return runs


def fly(job):
    """One run: (setting name, plant changes, initial states, seed, ticks, mode) -> its figures."""
    name, changes, starts, seed, ticks, mode = job
    cfg = load_config(REPO / 'config' / 'paper.yaml')
    if starts == HOVER:
        starts = {i: [*cfg.uav(i).initial_state[:3], 0.0, 0.0, 0.0] for i in cfg.ids}
    cfg = cfg.with_overrides(ticks=ticks, constraints=mode, initial_states=starts)
    cfg = dataclasses.replace(cfg, plant=PlantModel(**changes, seed=seed))
    start = time.perf_counter()
    result = Simulator(cfg).run()
    rows = result.record.sorted_trajectories()
    report = check_rows(cfg, rows)
    metrics = [result.metrics[k] for k in sorted(result.metrics)]
    solves = np.array([r.solve_time for r in rows if r.uav])
    return {'name': name, 'mode': mode, 'seed': seed, 'min_obstacle': report.min_obstacle,
            'min_inter': report.min_inter_uav, 'min_e3': min(m.safety for m in metrics),
            'e12': metrics[-1].position_matching, 'fallbacks': report.fallbacks,
            'speed': report.worst['speed (14c)'], 'height': report.worst['height (14d)'],
            'outside': [len(t) for t in ticks_outside(cfg, rows, TOL).values()],
            'slack': np.max([r.slack for r in rows if r.uav], axis=0),
            **solve_figures(solves), 'wall': time.perf_counter() - start}


def main():
    ns = sweep_args()
    settings = [(name, changes, None) for name, changes in SWEEPS] + [(name, {}, s) for name, s in STARTS]
    jobs = [(name, changes, starts, seed, ns.ticks, mode) for name, changes, starts in settings
            for seed in (ns.seeds if changes.keys() - {'model', 'actuator_lag'} else ns.seeds[:1]) for mode in MODES]
    start = time.perf_counter()
    runs = fly_all(fly, jobs, ns.jobs, lambda r: f'{r["name"]}, {r["mode"]}')
    cfg = load_config(REPO / 'config' / 'paper.yaml')
    base = {m: next(r for r in runs if r['name'] == SWEEPS[0][0] and r['mode'] == m) for m in MODES}
    print(f'scenario 1, {ns.ticks} ticks, seeds {ns.seeds}; d_o,saf {cfg.safety.obstacle_distance} m, '
          f'd_c,saf {cfg.safety.inter_uav_distance} m, E3 = 1 needs obstacle >= '
          f'{0.5 * (cfg.safety.obstacle_distance + cfg.safety.detection_range):g} m (eq. 21); bands '
          f'speed [{cfg.limits.speed_min:g}, {cfg.limits.speed_max:g}] m/s, height [{cfg.limits.height_min:g}, '
          f'{cfg.limits.height_max:g}] m')
    print('columns: min distances (m), min E3, E1,2 at the end and / the ideal plant of the same mode, fallbacks, '
          'how far the speed (m/s) and height (m) bands were left, ticks outside speed/height/d_c,saf/d_o,saf, '
          'the largest slack per kind ' + '/'.join(SLACK_KINDS) + ', solve p99 and max (ms)')
    print(f'{"setting":20} {"mode":4} {"runs":>4} {"obst":>6} {"inter":>6} {"E3":>6} {"E1,2":>6} {"/ideal":>6} '
          f'{"fallb":>5} {"speed+":>7} {"height+":>8} {"ticks outside":>15} {"largest slack":>23} '
          f'{"p99":>6} {"max":>7}')
    for name, _, _ in settings:
        for mode in MODES:
            mine = [r for r in runs if r['name'] == name and r['mode'] == mode]
            e12 = min(r['e12'] for r in mine)
            outside = np.max([r['outside'] for r in mine], axis=0)
            slack = np.max([r['slack'] for r in mine], axis=0)
            print(f'{name:20} {mode:4} {len(mine):>4} {min(r["min_obstacle"] for r in mine):>6.3f} '
                  f'{min(r["min_inter"] for r in mine):>6.3f} {min(r["min_e3"] for r in mine):>6.3f} {e12:>6.3f} '
                  f'{e12 / base[mode]["e12"]:>6.3f} {max(r["fallbacks"] for r in mine):>5d} '
                  f'{max(r["speed"] for r in mine):>7.3f} {max(r["height"] for r in mine):>8.3f} '
                  f'{"/".join(str(int(x)) for x in outside):>15} {"/".join(f"{x:.2g}" for x in slack):>23} '
                  f'{max(r["p99"] for r in mine) * 1e3:>6.2f} {max(r["max"] for r in mine) * 1e3:>7.1f}')
    ratio = base['soft']['median'] / base['hard']['median']
    print(f'baseline solve median (ideal plant, same run): hard {base["hard"]["median"] * 1e3:.3f} ms, '
          f'soft {base["soft"]["median"] * 1e3:.3f} ms (soft / hard {ratio:.2f})')
    print(f'{len(runs)} runs in {time.perf_counter() - start:.1f} s over {ns.jobs} processes '
          f'({sum(r["wall"] for r in runs) / len(runs):.2f} s a run)')


if __name__ == '__main__':
    main()
