"""The two tables of docs/scale.md's first part: the spectral radius, and the 200 s results.

1. rho of the linearised closed loop (core/stability.py) for the V of Table 1 extended to M UAVs
   (config/scenarios/v25.yaml with `count: M`), M in 10, 16, 17, 18, 25, 50, 100, over the
   generated chain and k_nearest (k = 2) graphs, with the paper's scheme and with relay.
2. The same V flown by the simulator for 200 s (no obstacles) with M = 25, 50, 100: E1,1 / E1,2
   at 200 s, the largest input jump |du| over the last 50 ticks (chatter shows as 3.0, the whole
   input box), and the time from which E1,2 stays >= 0.999 ("never" if it is below at the end).
   Flown in parallel over the cores.

    python bench/scale_tables.py [--counts 25 50 100] [--duration 200] [--jobs 2]
"""
import argparse
import os
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
from uav_dmpc.core.checks import check_rows  # noqa: E402
from uav_dmpc.core.config import load_config  # noqa: E402
from uav_dmpc.core.simulator import Simulator  # noqa: E402
from uav_dmpc.core.stability import analyse  # noqa: E402

GRAPHS = ('chain', 'k_nearest')
SCHEMES = ('paper', 'relay')


def v_config(folder, count, graph, scheme, duration):
    """The V with ``count`` UAVs, one generated graph, one scheme, no obstacles (as test/helpers/chains.py)."""
    path = Path(folder) / f'v{count}-{graph}-{scheme}.yaml'
    path.write_text(f'include: {REPO / "config" / "scenarios" / "v25.yaml"}\n'
                    f'run: {{duration: {duration}}}\n'
                    f'formation: {{shape: v, count: {count}, spacing: 5, initial_height: 1.8, '
                    f'initial_velocity: [2.5, 0, 0]}}\n'
                    f'topology: {{generate: {graph}, k: 2}}\nmpc: {{scheme: {scheme}}}\n')
    return load_config(path)


def fly(job):
    count, graph, scheme, duration = job
    with tempfile.TemporaryDirectory() as tmp:
        cfg = v_config(tmp, count, graph, scheme, duration)
    start = time.perf_counter()
    result = Simulator(cfg).run()
    last = max(result.plans)
    jumps = max(float(np.abs(result.plans[k][i].applied_input - result.plans[k - 1][i].applied_input).max())
                for k in range(last - 50, last + 1) for i in result.plans[k] if i)
    below = [k for k, m in result.metrics.items() if m.position_matching < 0.999]
    settled = None if last in below else (max(below, default=-1) + 1) * cfg.dt
    checks = check_rows(cfg, result.record.trajectories)
    final = result.metrics[last]
    return {'job': job, 'e11': final.velocity_consistency, 'e12': final.position_matching, 'jumps': jumps,
            'settled': settled, 'fallbacks': checks.fallbacks, 'ok': checks.ok(), 'wall': time.perf_counter() - start}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--radii', type=int, nargs='+', default=[10, 16, 17, 18, 25, 50, 100])
    ap.add_argument('--counts', type=int, nargs='+', default=[25, 50, 100])
    ap.add_argument('--duration', type=float, default=200.0)
    ap.add_argument('--jobs', type=int, default=os.cpu_count() or 1)
    ns = ap.parse_args()
    print('spectral radius rho of the linearised loop (core/stability.py; > 1: unstable, bold in docs/scale.md)')
    print(f'{"M":>4} ' + ' '.join(f'{g + ", " + s:>17}' for g in GRAPHS for s in SCHEMES))
    with tempfile.TemporaryDirectory() as tmp:
        for m in ns.radii:
            radii = [analyse(v_config(tmp, m, g, s, ns.duration)).radius for g in GRAPHS for s in SCHEMES]
            print(f'{m:>4} ' + ' '.join(f'{r:>17.4f}' for r in radii), flush=True)
    jobs = [(m, g, s, ns.duration) for m in ns.counts for g in GRAPHS for s in SCHEMES]
    start = time.perf_counter()
    with ProcessPoolExecutor(ns.jobs) as pool:
        runs = {r['job']: r for r in pool.map(fly, jobs)}
    print(f'\nthe simulator, {ns.duration:g} s, no obstacles: E1,1 / E1,2 at the end, |du| over the last 50 ticks, '
          'time to E1,2 >= 0.999 (from then on), fallbacks, (14c)-(14f)')
    print(f'{"UAVs, graph":16} {"scheme":6} {"E1,1":>7} {"E1,2":>7} {"|du|":>8} {"settled":>8} {"fallb":>5} checks')
    for m in ns.counts:
        for g in GRAPHS:
            for s in SCHEMES:
                r = runs[(m, g, s, ns.duration)]
                settled = 'never' if r['settled'] is None else f'{r["settled"]:.1f} s'
                print(f'{f"{m}, {g}":16} {s:6} {r["e11"]:>7.4f} {r["e12"]:>7.4f} {r["jumps"]:>8.2g} {settled:>8} '
                      f'{r["fallbacks"]:>5} {"hold" if r["ok"] else "VIOLATED"}')
    print(f'{len(jobs)} runs in {time.perf_counter() - start:.0f} s over {ns.jobs} processes')


if __name__ == '__main__':
    main()
