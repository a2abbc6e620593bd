"""1000 UAVs in the simulator (issue 20, item 4): config/scenarios/v1000.yaml, 60 s (300 ticks).

Flown with --jobs 1 and --jobs 2 in this one bench run (or the jobs given), each in a process of
its own: the agents' build (start), the time per tick, the peak memory (the run's process's peak
RSS plus each worker's, from /proc at the last tick), the position matching E1,2 at the end and
the time from which it stays >= 0.999, and whether the runs are the same to 0 m (a digest of
every plan). The baseline of the machine's speed is --jobs 1 itself.

    python bench/sim_1000.py [--ticks 300] [--jobs 1 2] [--config config/scenarios/v1000.yaml]
"""
import argparse
import hashlib
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
from uav_dmpc.core.config import load_config  # noqa: E402
from uav_dmpc.core.simulator import Simulator  # noqa: E402


def rss_mib(pid: int | str = 'self') -> float:
    """VmHWM (peak RSS) of a process, MiB."""
    for line in Path(f'/proc/{pid}/status').read_text().splitlines():
        if line.startswith('VmHWM:'):
            return int(line.split()[1]) / 1024
    return float('nan')


def fly(config: str, ticks: int, jobs: int) -> dict[str, object]:
    """One run in this process (a fresh one per --jobs, so each peak memory is its own)."""
    cfg = load_config(config).with_overrides(ticks=ticks)
    start = time.perf_counter()
    sim = Simulator(cfg, jobs=jobs)
    built = time.perf_counter() - start
    workers = [p.pid for p in getattr(sim.crew, 'procs', [])]
    peaks: dict[int, float] = {}
    digest = hashlib.sha256()

    def seen(k: int, plans: dict, value: object) -> None:
        for i in sorted(plans):
            digest.update(plans[i].states.tobytes())
        if k == ticks:       # the workers' peaks, before the run closes them
            peaks.update({pid: rss_mib(pid) for pid in workers})
    result = sim.run(on_tick=seen)
    e12 = [result.metrics[k].position_matching for k in sorted(result.metrics)]
    return {'start': built, 'per_tick': (sim.wall_time or 0.0) / (ticks + 1), 'e12': e12,
            'memory': (rss_mib() + sum(peaks.values())) / 1024, 'digest': digest.hexdigest(), 'dt': cfg.dt}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--config', default=str(REPO / 'config' / 'scenarios' / 'v1000.yaml'))
    ap.add_argument('--ticks', type=int, default=300)
    ap.add_argument('--jobs', type=int, nargs='+', default=[1, 2])
    ap.add_argument('--one', type=int, help=argparse.SUPPRESS)     # a run of this bench's, in its own process
    ns = ap.parse_args()
    if ns.one:
        print(json.dumps(fly(ns.config, ns.ticks, ns.one)))
        return 0
    cfg = load_config(ns.config)
    print(f'{Path(ns.config).name}: {len(cfg.ids)} UAVs, ticks 0..{ns.ticks} ({ns.ticks * cfg.dt:.0f} s)', flush=True)
    print('| jobs | start s | s per tick | ticks speed-up | peak memory GiB (sum of its processes) | '
          'E1,2 at the end | E1,2 >= 0.999 from | same run |')
    print('|---|---|---|---|---|---|---|---|')
    first: dict[str, object] | None = None
    for jobs in ns.jobs:
        proc = subprocess.run([sys.executable, __file__, '--config', ns.config, '--ticks', str(ns.ticks),
                               '--one', str(jobs)], capture_output=True, text=True, timeout=7200)
        if proc.returncode:
            print(f'| {jobs} | failed: {proc.stderr.strip().splitlines()[-1:]} |')
            continue
        run = json.loads(proc.stdout.strip().splitlines()[-1])
        first = first or run
        e12 = np.array(run['e12'])
        below = np.flatnonzero(e12 < 0.999)
        good = 0 if not len(below) else int(below[-1]) + 1
        converged = f'{good * run["dt"]:.1f} s' if good < len(e12) else 'never'
        print(f'| {jobs} | {run["start"]:.1f} | {run["per_tick"]:.3f} | {first["per_tick"] / run["per_tick"]:.2f}x | '
              f'{run["memory"]:.2f} | {e12[-1]:.5f} | {converged} | '
              f'{"yes, to 0 m" if run["digest"] == first["digest"] else "NO"} |', flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
