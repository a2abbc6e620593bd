"""The simulator with its agents solved in worker processes (sim --jobs N, issue 20 item 3).

The same run flown with --jobs 1 and --jobs 2 (and more if asked), in this one bench run: wall
time per tick, the ratio to --jobs 1, and whether the run is the same to 0 m (it must be).

    python bench/sim_jobs.py [--config config/paper.yaml] [--ticks 150] [--jobs 2]
"""
import argparse
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
from uav_dmpc.core.config import load_config  # noqa: E402
from uav_dmpc.core.simulator import Simulator  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--config', default=str(REPO / 'config' / 'paper.yaml'))
    ap.add_argument('--ticks', type=int, default=150)
    ap.add_argument('--jobs', type=int, nargs='+', default=[2])
    ns = ap.parse_args()
    cfg = load_config(ns.config).with_overrides(ticks=ns.ticks)
    runs = {}
    for jobs in (1, *ns.jobs):
        start = time.perf_counter()
        sim = Simulator(cfg, jobs=jobs)      # the workers' start (spawned interpreters, solvers) counted too
        result = sim.run()
        runs[jobs] = (time.perf_counter() - start, sim.wall_time, result)
    base_total, base_ticks, base = runs[1]
    print(f'{Path(ns.config).name}: {len(cfg.uavs)} UAVs, ticks 0..{ns.ticks}')
    print('| jobs | total s (start + ticks) | ticks s | ms per tick | ticks speed-up | same run |')
    print('|---|---|---|---|---|---|')
    for jobs, (total, ticks_s, result) in runs.items():
        same = all(np.array_equal(p.states, result.plans[k][i].states) for k, plans in base.plans.items()
                   for i, p in plans.items())
        print(f'| {jobs} | {total:.2f} | {ticks_s:.2f} | {ticks_s / (ns.ticks + 1) * 1e3:.1f} | '
              f'{base_ticks / ticks_s:.2f}x | {"yes, to 0 m" if same else "NO"} |')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
