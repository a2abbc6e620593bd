"""The simulator with its agents solved in worker processes (sim --jobs N, issue 20 item 3).

The same run flown with --jobs 1 and --jobs 2 (and more if asked), alternated --repeat times in this
one bench run: the median wall time per tick, its ratio to --jobs 1, and whether every run is the
same to 0 m (it must be).

    python bench/sim_jobs.py [--config config/paper.yaml] [--ticks 150] [--jobs 2] [--repeat 5]
"""
import argparse
import statistics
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
    ap.add_argument('--repeat', type=int, default=5, help='runs of each, alternated (the figures are medians)')
    ns = ap.parse_args()
    cfg = load_config(ns.config).with_overrides(ticks=ns.ticks)
    totals: dict[int, list[float]] = {j: [] for j in (1, *ns.jobs)}
    ticking: dict[int, list[float]] = {j: [] for j in totals}
    first = None
    same = {j: True for j in totals}
    for _ in range(ns.repeat):
        for jobs in totals:          # alternated: a slow spell of the machine hits every setting alike
            start = time.perf_counter()
            sim = Simulator(cfg, jobs=jobs)      # the workers' start (spawned interpreters, solvers) counted too
            result = sim.run()
            totals[jobs].append(time.perf_counter() - start)
            ticking[jobs].append(sim.wall_time or 0.0)
            first = first or result
            same[jobs] &= all(np.array_equal(p.states, result.plans[k][i].states) for k, plans in first.plans.items()
                              for i, p in plans.items())
    base = statistics.median(ticking[1])
    print(f'{Path(ns.config).name}: {len(cfg.uavs)} UAVs, ticks 0..{ns.ticks}, medians of {ns.repeat} runs each')
    print('| jobs | total s (start + ticks) | ticks s | ms per tick | ticks speed-up | same run |')
    print('|---|---|---|---|---|---|')
    for jobs in totals:
        t = statistics.median(ticking[jobs])
        print(f'| {jobs} | {statistics.median(totals[jobs]):.2f} | {t:.2f} | {t / (ns.ticks + 1) * 1e3:.1f} | '
              f'{base / t:.2f}x | {"yes, to 0 m" if same[jobs] else "NO"} |')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
