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

The study is a campaign (config/campaigns/robustness.yaml) flown on a local Dask cluster of
--jobs workers (uav_dmpc.launch.campaign); ROBUSTNESS_OUT=DIR keeps its folder and runs.parquet.

    python bench/robustness.py [--seeds 0 1 2] [--ticks 200] [--jobs 2]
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
from uav_dmpc.core.campaign import campaign_from_mapping, expand  # noqa: E402
from uav_dmpc.core.checks import SAFE_SET  # noqa: E402
from uav_dmpc.core.config import SLACK_KINDS, load_config  # noqa: E402
from uav_dmpc.launch.campaign import run_campaign  # noqa: E402
from uav_dmpc.storage.share import find_config  # noqa: E402

CAMPAIGN = REPO / 'config' / 'campaigns' / 'robustness.yaml'   # the settings, seeds and modes: this study's campaign
BASELINE = 'ideal (baseline)'
MODES = ('hard', 'soft')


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


def campaign(seeds, ticks):
    """config/campaigns/robustness.yaml with this command line's seeds (the random settings) and run length."""
    spec = yaml.safe_load(CAMPAIGN.read_text())
    spec['ticks'] = ticks
    spec['vary'][0]['plant.seed'] = list(seeds)        # gusts and noise: every seed
    spec['vary'][1]['plant.seed'] = list(seeds[:1])    # the ideal plant, a lag, a start: deterministic
    return campaign_from_mapping(spec, CAMPAIGN, find_config)


def main():
    ns = sweep_args()
    keep = os.environ.get('ROBUSTNESS_OUT')            # keep the campaign folder (its runs.parquet) there
    c = campaign(ns.seeds, ns.ticks)
    runs = expand(c)
    progress = Progress()
    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(keep) if keep else Path(tmp)
        rows = run_campaign(c, runs, out, workers=ns.jobs,
                            on_progress=lambda t: progress.update(t.line()))
    progress.end()
    failed = [r for r in rows if r['status'] != 'ok']
    if failed:
        sys.exit(f'robustness: {len(failed)} runs failed, first: {failed[0]["case"]}: {failed[0]["error"]}')
    cases = [a for g in c.grids for a in g.axes if a.labels]
    names = [cases[1].labels[0], *cases[0].labels, *cases[1].labels[1:]]   # the baseline first, then as listed
    cfg = load_config(REPO / 'config' / 'paper.yaml')
    base = {m: next(r for r in rows if r['case'] == BASELINE and r['mpc.constraints'] == m) for m in MODES}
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
    for name in names:
        for mode in MODES:
            mine = [r for r in rows if r['case'] == name and r['mpc.constraints'] == mode]
            e12 = min(r['final_position_matching'] for r in mine)
            outside = [max(int(r[f'ticks_outside_{k}']) for r in mine) for k in SAFE_SET]
            slack = [max(r[f'slack_{k}'] for r in mine) for k in SLACK_KINDS]
            print(f'{name:20} {mode:4} {len(mine):>4} {min(r["min_obstacle_distance"] for r in mine):>6.3f} '
                  f'{min(r["min_inter_uav_distance"] for r in mine):>6.3f} {min(r["min_safety"] for r in mine):>6.3f} '
                  f'{e12:>6.3f} {e12 / base[mode]["final_position_matching"]:>6.3f} '
                  f'{max(int(r["fallbacks"]) for r in mine):>5d} '
                  f'{max(r["speed_excursion"] for r in mine):>7.3f} {max(r["height_excursion"] for r in mine):>8.3f} '
                  f'{"/".join(str(x) for x in outside):>15} {"/".join(f"{x:.2g}" for x in slack):>23} '
                  f'{max(r["solve_p99"] for r in mine) * 1e3:>6.2f} {max(r["solve_max"] for r in mine) * 1e3:>7.1f}')
    ratio = base['soft']['solve_median'] / base['hard']['solve_median']
    print(f'baseline solve median (ideal plant, same run): hard {base["hard"]["solve_median"] * 1e3:.3f} ms, '
          f'soft {base["soft"]["solve_median"] * 1e3:.3f} ms (soft / hard {ratio:.2f})')
    print(f'{len(rows)} runs in {time.perf_counter() - start:.1f} s over {ns.jobs} processes '
          f'({sum(r["wall_time"] for r in rows) / len(rows):.2f} s a run)')


if __name__ == '__main__':
    main()
