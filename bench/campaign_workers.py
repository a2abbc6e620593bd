"""A campaign on this machine's local Dask cluster: --workers 2 against --workers 1 (issue 21).

The robustness study (config/campaigns/robustness.yaml) with as many plant seeds as make at
least --runs runs, flown from an empty folder and timed as a user waits for it (the cluster's
start included): on 1 worker, then on 2, --repeat times alternated. It prints both times and
their ratio, the hand-written process pool's time for the same runs on 2 processes beside them
(what the study cost before it was a campaign), and then checks that every row of the 2-worker
table equals the 1-worker row and the run flown again from its config.yaml as ``sim`` flies it
(core.config.load_config, the simulator, the same measures), to 0 m.

    python bench/campaign_workers.py [--runs 200] [--ticks 200] [--repeat N] [--skip-pool] [--skip-check]
"""
import argparse
import os
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import yaml

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
from uav_dmpc.cli.common import Progress  # noqa: E402
from uav_dmpc.core.campaign import MEASURES, Flown, campaign_from_mapping, expand, fly, measure  # noqa: E402
from uav_dmpc.core.config import load_config  # noqa: E402
from uav_dmpc.core.simulator import Simulator  # noqa: E402
from uav_dmpc.launch.campaign import run_campaign  # noqa: E402
from uav_dmpc.storage.share import find_config  # noqa: E402

CAMPAIGN = REPO / 'config' / 'campaigns' / 'robustness.yaml'
EXACT = [m for m, v in MEASURES.items() if not v.timing]


def study(runs, ticks):
    """The robustness campaign with the fewest seeds 0..S-1 that make >= ``runs`` runs, and every measure."""
    for seeds in range(1, 1000):
        spec = yaml.safe_load(CAMPAIGN.read_text())
        spec |= {'ticks': ticks, 'measures': 'all'}
        spec['vary'][0]['plant.seed'] = list(range(seeds))
        c = campaign_from_mapping(spec, CAMPAIGN, find_config)
        specs = expand(c)
        if len(specs) >= runs:
            return c, specs, seeds
    raise SystemExit(f'no campaign of {runs} runs')


def direct(path):
    """A run flown again from its config.yaml, as python -m uav_dmpc.sim does, and its exact measures."""
    cfg = load_config(path)
    result = Simulator(cfg).run()
    return measure(Flown(cfg, result.record.sorted_trajectories(), result.record.sorted_metrics()), EXACT)


def pool_fly(job):
    key, text = job
    return fly(key, text, EXACT).status


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--runs', type=int, default=200)
    ap.add_argument('--ticks', type=int, default=200)
    ap.add_argument('--skip-pool', action='store_true', help='no hand-written process pool baseline')
    ap.add_argument('--skip-check', action='store_true', help='no check of the rows against a direct flight')
    ap.add_argument('--repeat', type=int, default=1,
                    help='fly the 1-worker and 2-worker campaigns this many times, alternated; medians')
    ns = ap.parse_args()
    c, specs, seeds = study(ns.runs, ns.ticks)
    print(f'robustness campaign: {len(specs)} runs ({seeds} plant seeds), {ns.ticks} ticks each, '
          f'{os.cpu_count()} cores')
    progress = Progress()
    flights, tables = {1: [], 2: []}, {}
    with tempfile.TemporaryDirectory() as tmp:
        for n in range(ns.repeat):
            for workers in (1, 2):   # alternated: a drift of the machine's speed falls on both alike
                out = Path(tmp) / f'w{workers}-{n}'
                start = time.perf_counter()
                rows = run_campaign(c, specs, out, workers=workers,
                                    on_progress=lambda t, w=workers: progress.update(f'--workers {w}: {t.line()}'))
                took = time.perf_counter() - start
                flights[workers].append(took)
                progress.end()
                bad = [r for r in rows if r['status'] != 'ok']
                if bad:
                    raise SystemExit(f'{len(bad)} runs failed: {bad[0]["error"]}')
                tables[workers] = {r['key']: r for r in rows}
                print(f'--workers {workers}: {took:.1f} s ({took / len(rows):.3f} s a run)', flush=True)
        times = {w: float(np.median(t)) for w, t in flights.items()}
        pairs = [a / b for a, b in zip(flights[1], flights[2], strict=True)]
        print(f'--workers 2 is {times[1] / times[2]:.2f}x faster than --workers 1 (medians of {ns.repeat}; '
              f'pair by pair {", ".join(f"{p:.2f}" for p in pairs)}; target >= 1.8)')
        if not ns.skip_pool:
            start = time.perf_counter()
            with ProcessPoolExecutor(2) as pool:
                statuses = list(pool.map(pool_fly, [(s.key, s.text) for s in specs]))
            pool_time = time.perf_counter() - start
            print(f'baseline, the same runs on a hand-written process pool of 2: {pool_time:.1f} s '
                  f'(the 2-worker campaign takes {times[2] / pool_time:.2f}x that; {statuses.count("ok")} ok)')
        same = sum(all(tables[2][k][m] == tables[1][k][m] for m in EXACT) for k in tables[2])
        print(f'rows equal between --workers 1 and 2 (all {len(EXACT)} measures but the solve times): '
              f'{same}/{len(tables[2])}', flush=True)
        if ns.skip_check:
            return
        out = Path(tmp) / f'w2-{ns.repeat - 1}' / 'runs'
        with ProcessPoolExecutor(2) as pool:
            flown = dict(zip(tables[2], pool.map(direct, [out / k / 'config.yaml' for k in tables[2]]), strict=True))
        equal = sum(all(tables[2][k][m] == flown[k][m] for m in EXACT) for k in tables[2])
        print(f'rows equal to the run flown again from its config.yaml (as sim): {equal}/{len(tables[2])}')
        if same != len(tables[2]) or equal != len(tables[2]):
            raise SystemExit('a campaign row differs from its run flown directly')


if __name__ == '__main__':
    main()
