"""Engaging a fleet in flight, in real time (issue 16): the figures of docs/robustness.md's last table.

External vehicles (test/helpers/external_vehicles.py: a process that imports nothing of uav_dmpc)
fly config/scenarios/engage.yaml from before the swarm starts: the tracking UAVs hover (below the
speed band), UAV 3 2.06 m from an obstacle, UAV 5 above the height band, UAV 0 at 3 m/s.
`bringup --vehicles external` then takes them wherever they are at tick 0. Flown quiet, and with a
busy process (`python -c 'while True: pass'`) on one of the two cores; with mpc.constraints soft
(the default) and hard (the paper's problem), the same runs in one bench run; soft without the
budget rescue (mpc.solver.budget_rescue '', the baseline of the L-BFGS SQP rescue); and soft
with all ten agents in one process (--agents-per-process 10: 5 processes instead of 14 on the
two cores).

Per run, from the bag's plans: the exit code, the UAVs lost, the solve time p99 / max against
mpc.solver.time_budget, the solves stopped at the budget, rescued by the budget rescue and by
IPOPT, the fallbacks (all, and after tick 10), and from tick 10 on how far the speed and height
bands were left and the min inter-UAV / obstacle distances.

    python bench/engage.py [--ticks 120] [--domain-id 91]
"""
import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
from uav_dmpc.core.checks import check_rows  # noqa: E402
from uav_dmpc.core.config import load_config  # noqa: E402
from uav_dmpc.storage.bag import deserialize, read_bag  # noqa: E402
from uav_dmpc.storage.records import read_record  # noqa: E402

CONFIG = REPO / 'config' / 'scenarios' / 'engage.yaml'
HELPER = REPO / 'test' / 'helpers' / 'external_vehicles.py'


def fly(out, domain, ticks, mode, busy, group, budget_rescue=True):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               FASTRTPS_DEFAULT_PROFILES_FILE=str(REPO / 'config' / 'fastdds.xml'))
    config = CONFIG
    if not budget_rescue:
        config = Path(str(out) + '-config.yaml')
        config.write_text(f'include: {CONFIG}\nmpc:\n  solver:\n    budget_rescue: ""\n')
    hog = subprocess.Popen([sys.executable, '-c', 'while True: pass']) if busy else None
    vehicles = subprocess.Popen([sys.executable, str(HELPER), str(CONFIG)], env=env, stdout=subprocess.PIPE,
                                stderr=subprocess.DEVNULL, text=True)
    try:
        if vehicles.stdout.readline().strip() != 'READY':   # a bench, not a test: a hang is seen and Ctrl-C'd
            raise SystemExit('the vehicles did not start')
        run = subprocess.run([sys.executable, '-m', 'uav_dmpc.bringup', str(config), '--vehicles', 'external',
                              '--ticks', str(ticks), '--constraints', mode, '--domain-id', str(domain),
                              '--out', str(out), '--no-progress', '--no-report', '--record', str(out) + '-bag',
                              '--agents-per-process', str(group)],
                             cwd=REPO, env=env, capture_output=True, text=True, timeout=600)
    finally:
        vehicles.terminate()
        vehicles.wait(timeout=30)
        if hog is not None:
            hog.kill()
            hog.wait(timeout=30)
    cfg = load_config(CONFIG)
    rows = [r for r in read_record(out, cfg.dt).trajectories if r.uav]
    late = [r for r in rows if r.tick >= 10]
    report = check_rows(cfg, late)
    solves = np.array([r.solve_time for r in rows if r.status == 'ok' or r.solve_time > 0])
    statuses = [deserialize(raw, kind).solver_status for _, kind, _, raw in read_bag(
        str(out) + '-bag', {f'/uav{u.id}/predicted_trajectory' for u in cfg.uavs})]
    lines = run.stdout.splitlines()
    degraded = next((n for n, line in enumerate(lines) if 'DEGRADED' in line), len(lines))
    lost = sum(1 for line in lines[degraded + 1:] if line.startswith('    '))   # one line per lost UAV
    return {'code': run.returncode, 'lost': lost, 'p99': float(np.percentile(solves, 99)), 'max': float(solves.max()),
            'budget_hits': sum(s.startswith('time budget') for s in statuses),
            'budget_rescues': sum('; budget rescue' in s for s in statuses),
            'ipopt_rescues': sum('; rescue ipopt' in s and 'not started' not in s for s in statuses),
            'fallbacks': sum(r.status == 'fallback' for r in rows),
            'late_fallbacks': sum(r.status == 'fallback' for r in late), 'speed': report.worst['speed (14c)'],
            'height': report.worst['height (14d)'], 'inter': report.min_inter_uav, 'obstacle': report.min_obstacle,
            'budget': cfg.solver.time_budget}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--ticks', type=int, default=120)
    ap.add_argument('--domain-id', type=int, default=91)
    ns = ap.parse_args()
    cfg = load_config(CONFIG)
    print(f'{CONFIG.relative_to(REPO)}, {ns.ticks} ticks in real time (dt {cfg.dt} s), external vehicles; '
          f'time budget {cfg.solver.time_budget * 1e3:.0f} ms; from tick 10 on: band excursions, min distances '
          f'(d_c,saf {cfg.safety.inter_uav_distance}, d_o,saf {cfg.safety.obstacle_distance} m)')
    print(f'{"mode":14} {"agents/proc":>11} {"busy core":9} {"exit":>4} {"lost":>4} {"p99 ms":>7} {"max ms":>7} '
          f'{"budget hits":>11} {"lbfgs":>5} {"ipopt":>5} {"fallbacks":>9} {"after 10":>8} {"speed+":>7} '
          f'{"height+":>7} {"inter m":>7} {"obst m":>7}')
    # (busy core, constraints, agents per process, budget rescue)
    runs = ((False, 'soft', 1, True), (False, 'soft', 1, False), (True, 'soft', 1, True), (True, 'soft', 1, False),
            (False, 'hard', 1, True), (True, 'hard', 1, True), (False, 'soft', 10, True), (True, 'soft', 10, True))
    with tempfile.TemporaryDirectory() as tmp:
        for busy, mode, group, rescue in runs:
            start = time.perf_counter()
            r = fly(Path(tmp) / f'{mode}-{busy}-{group}-{rescue}', ns.domain_id, ns.ticks, mode, busy, group, rescue)
            label = mode if rescue else f'{mode}, no lbfgs'
            print(f'{label:14} {group:>11} {"yes" if busy else "no":9} {r["code"]:>4} {r["lost"]:>4} '
                  f'{r["p99"] * 1e3:>7.1f} {r["max"] * 1e3:>7.1f} {r["budget_hits"]:>11} {r["budget_rescues"]:>5} '
                  f'{r["ipopt_rescues"]:>5} {r["fallbacks"]:>9} '
                  f'{r["late_fallbacks"]:>8} {r["speed"]:>7.3f} {r["height"]:>7.3f} {r["inter"]:>7.3f} '
                  f'{r["obstacle"]:>7.3f}   ({time.perf_counter() - start:.0f} s)', flush=True)

if __name__ == '__main__':
    main()
