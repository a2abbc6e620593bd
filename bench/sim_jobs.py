"""The simulator with its agents solved in worker processes (sim --jobs N, issue 20 item 3).

The same run flown with --jobs 1 and --jobs 2 (and more if asked), alternated --repeat times in this
one bench run: the median wall time per tick, its ratio to --jobs 1, and whether every run is the
same to 0 m (it must be).

    python bench/sim_jobs.py [--config config/paper.yaml] [--ticks 150] [--jobs 2] [--repeat 5]

The machine's own ceiling is measured beside them: two independent --jobs 1 runs side by side, in
two processes that share nothing. Each is slower than a run alone (the cores' shared cache and
memory, the host), so no --jobs 2 can beat 2 x alone / side by side: that is the ceiling printed.
"""
import argparse
import multiprocessing as mp
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
from uav_dmpc.core.config import load_config  # noqa: E402
from uav_dmpc.core.simulator import Simulator  # noqa: E402


def _alone(config: str, ticks: int, start: Any, out: Any) -> None:
    sim = Simulator(load_config(config).with_overrides(ticks=ticks))
    start.wait()      # both built: their ticks fly at the same time
    sim.run()
    out.put(sim.wall_time or 0.0)


def side_by_side(config: str, ticks: int) -> float:
    """The ticks' wall time of two independent --jobs 1 runs flown at once (the slower one's), s."""
    context = mp.get_context('spawn')
    start, out = context.Barrier(2), context.Queue()
    procs = [context.Process(target=_alone, args=(config, ticks, start, out)) for _ in range(2)]
    for proc in procs:
        proc.start()
    times = [out.get(timeout=600) for _ in procs]
    for proc in procs:
        proc.join(timeout=60)
    return max(times)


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
    paired: list[float] = []
    for _ in range(ns.repeat):
        paired.append(side_by_side(ns.config, ns.ticks))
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
    ceiling = 2 * base / statistics.median(paired)
    print(f'two independent --jobs 1 runs side by side: {statistics.median(paired):.2f} s of ticks each, against '
          f'{base:.2f} s alone: the ceiling of 2 processes on this machine is {ceiling:.2f}x')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
