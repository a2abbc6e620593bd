"""Flying a campaign's runs on a Dask cluster: a LocalCluster on this machine, or a running scheduler.

Each run is one Dask task that flies the simulator in a worker process and returns its outcome;
this process writes every finished run to the campaign folder (storage.campaign) as it comes, so
a worker on another host needs no shared file system. A run already in the folder is not sent
again (resumable); a worker that dies has its runs given to another by the scheduler (a run that
killed workers ``allowed-failures`` times is recorded as failed); a run that raises is recorded as
failed with its error. Ctrl-C cancels what is in flight, and what finished is in the table.
"""
from __future__ import annotations

import copy
import logging
import signal
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, cast

import numpy as np

from ..core.campaign import Campaign, Outcome, RunSpec, Value, expand, fly, set_key
from ..core.errors import InputError, RunFailed
from ..core.summary import HEADLINE_METRICS
from ..core.tuning import Probe
from ..storage.campaign import Row, done_rows, prepare, write_outcome, write_table

if TYPE_CHECKING:
    from distributed import Client, Future

TABLE_EVERY = 10.0   # s: runs.parquet is rewritten this often during a campaign (row.json is the truth)
WEIGHT = 'mpc.obstacle_weight'   # lambda_{i,1}: what tune searches
TASK = 'uav_dmpc-run-'           # a run's Dask task key: this, then the run's key
# The local cluster's settings (docs/campaigns.md gives them to workers on other hosts). Measured on
# this 2-core machine: an idle 2-worker cluster took 12 % of a core with Dask's defaults, 2.5 % with
# these, and each of those cores is a worker's; the profiler's stack sampling made a run 6-10 %
# slower; MALLOC_TRIM_THRESHOLD_ (set by the nanny) fixes glibc's mmap threshold, a run's numpy
# arrays are then mapped and unmapped each time (0.94x the time without it, noisy: 0.83-1.11).
QUIET_CLUSTER = {
    'distributed.worker.profile.enabled': False,
    'distributed.admin.tick.interval': '1s',              # the event loop's watchdog (default 20 ms)
    'distributed.admin.system-monitor.interval': '5s',    # the dashboard's CPU and memory samples (500 ms)
    'distributed.worker.memory.monitor-interval': '1s',   # the memory limit's check (100 ms)
    'distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_': None,
}


def fly_task(key: str, text: str, measures: Sequence[str], keep_trajectories: bool = False) -> Outcome:
    """A Dask task: one run flown in the worker that runs it, named by that worker's address."""
    from distributed import get_worker
    try:
        worker = get_worker().address
    except ValueError:   # not in a worker (a test calling it directly)
        worker = ''
    return fly(key, text, measures, worker, keep_trajectories)


@dataclass
class Tally:
    """How far a campaign is: what the progress line and the end's summary say."""

    total: int
    skipped: int = 0
    done: int = 0
    failed: int = 0
    started: float = field(default_factory=time.monotonic)

    def line(self) -> str:
        left = self.total - self.skipped - self.done
        elapsed = time.monotonic() - self.started
        eta = f'{elapsed / self.done * left:.0f} s' if self.done else '-'
        return (f'{self.done + self.skipped}/{self.total} runs ({self.skipped} from before), '
                f'{self.failed} failed, ETA {eta}')


def open_client(workers: int, scheduler: str | None) -> Client:
    """A client of the running scheduler ``scheduler``, or of a new local cluster of ``workers`` processes."""
    import dask
    from distributed import Client, LocalCluster
    if scheduler:
        try:
            return Client(scheduler, timeout=30)
        except (OSError, TimeoutError) as exc:
            raise InputError(f'--scheduler {scheduler}: cannot connect ({str(exc).splitlines()[0]})') from None
    # one thread a worker: a run is CPU-bound Python and C, and the solvers' memories are per thread.
    # The workers start with SIGINT ignored (inherited; Python then installs no KeyboardInterrupt): a
    # Ctrl-C reaches the whole foreground group, and stopping is this process's to do, in order (one in
    # the seconds the cluster takes to start is ignored)
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        with dask.config.set(QUIET_CLUSTER):
            # the workers' own log is Dask's, not the runs' (a run's error comes back as its outcome): at
            # ERROR, a Ctrl-C that closed the scheduler during a worker's heartbeat printed its traceback
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                                   silence_logs=logging.CRITICAL)
    finally:
        signal.signal(signal.SIGINT, previous)
    return Client(cluster)


def run_campaign(c: Campaign, runs: Sequence[RunSpec], out: Path, *, workers: int = 1, scheduler: str | None = None,
                 retry_failed: bool = False, on_progress: Callable[[Tally], None] | None = None,
                 client: Client | None = None) -> list[Row]:
    """Fly every run of ``runs`` not yet in ``out``, write each as it finishes; the rows of all, in order.

    On ``client`` if given (it stays open), else on a client of its own (``open_client``), closed at the end.
    """
    from distributed import as_completed
    from distributed.client import FutureCancelledError

    rows = done_rows(out, [r.key for r in runs], c.measures)
    if retry_failed:
        rows = {k: r for k, r in rows.items() if r.get('status') != 'failed'}
    tally = Tally(len(runs), skipped=len(rows))
    for spec in runs:   # invalid draws are recorded at once: there is nothing to fly
        if spec.key not in rows and spec.problem:
            rows[spec.key] = write_outcome(out, spec, Outcome(spec.key, 'invalid', spec.problem), c.measures)
            tally.done += 1
            tally.failed += 1
    todo = [r for r in runs if r.key not in rows]

    def table() -> None:
        write_table(out, [rows[r.key] for r in runs if r.key in rows], c.columns, c.measures)

    if not todo:
        table()
        return [rows[r.key] for r in runs]
    for spec in todo:
        prepare(out, spec)
    # sent in the order of their keys (hashes: a shuffle, the same each time), so a grid's slow corner
    # (its last levels, often the hardest) is spread over the campaign instead of idling workers at its end
    todo.sort(key=lambda s: s.key)
    own = client is None
    client = open_client(workers, scheduler) if client is None else client
    futures: list[Future] = []
    try:
        futures = [client.submit(fly_task, s.key, s.text, c.measures, c.keep_trajectories, key=f'{TASK}{s.key}',
                                 pure=False) for s in todo]
        spec_of = {f.key: s for f, s in zip(futures, todo, strict=True)}
        last = time.monotonic()
        if on_progress:
            on_progress(tally)
        for future in as_completed(futures):
            spec = spec_of[future.key]
            try:
                outcome = future.result()
            except FutureCancelledError:
                continue
            except Exception as exc:   # noqa: BLE001  (KilledWorker: the run took workers down with it)
                outcome = Outcome(spec.key, 'failed', f'{type(exc).__name__}: {str(exc).splitlines()[0]}'[:500])
            future.release()
            rows[spec.key] = write_outcome(out, spec, outcome, c.measures)
            tally.done += 1
            tally.failed += outcome.status != 'ok'
            if on_progress:
                on_progress(tally)
            if time.monotonic() - last > TABLE_EVERY:
                table()
                last = time.monotonic()
    finally:
        for f in futures:
            f.cancel()
        if own:
            close_client(client)
        table()
    return [rows[r.key] for r in runs]


def close_client(client: Client) -> None:
    """Close the client and, if it made one, its local cluster (a stop during close must not lose the table)."""
    cluster = client.cluster
    try:
        client.close(timeout=10)
        if cluster is not None:
            cluster.close(timeout=10)
    except (OSError, TimeoutError, RuntimeError, KeyboardInterrupt):
        pass


def check_tunable(c: Campaign) -> None:
    """InputError if the campaign varies the weight tune searches."""
    for g in c.grids:
        cased = any(WEIGHT in cast(dict[str, Value], v) for a in g.axes if a.labels for v in a.values)
        if cased or any(a.key == WEIGHT for a in g.axes) or any(d.key == WEIGHT for d in g.draws):
            raise InputError(f'{c.source}: varies {WEIGHT}, the weight tune searches')


def campaign_probe(c: Campaign, out: Path, client: Client,
                   on_progress: Callable[[Tally], None] | None = None) -> Callable[[float], Probe]:
    """Tune over a campaign: lambda = w probed by flying every run of ``c`` at w (core.tuning.bisect_probes).

    The probe is safe when every run flew with E3 = 1 throughout; its metrics are each headline metric's
    lowest minimum over the runs and its mean over them. The runs go to ``out``, keyed by configuration:
    a tune started again reuses every probe it finished.
    """
    check_tunable(c)
    measures = tuple(dict.fromkeys([*c.measures, *(f'{k}_{n}' for n in HEADLINE_METRICS for k in ('min', 'mean'))]))
    probed: dict[str, Row] = {}

    def at(w: float) -> Probe:
        data = copy.deepcopy(c.data)
        set_key(data, WEIGHT, w)
        at_w = replace(c, data=data, measures=measures)
        rows = run_campaign(at_w, expand(at_w), out, client=client, on_progress=on_progress)
        probed.update({r['key']: {**r, WEIGHT: w} for r in rows})
        write_table(out, list(probed.values()), (*c.columns, WEIGHT), measures)   # every probe's runs
        flown = [r for r in rows if r['status'] == 'ok']
        if not flown:
            raise RunFailed(f'lambda {w:g}: no run of the campaign flew ({rows[0]["error"] if rows else "no runs"})')
        stats = {n: (min(float(r[f'min_{n}']) for r in flown), float(np.mean([r[f'mean_{n}'] for r in flown])))
                 for n in HEADLINE_METRICS}
        # a run that failed is no proof of safety: the probe is unsafe
        safety = stats['safety'][0] if len(flown) == len(rows) else min(stats['safety'][0], 0.0)
        return Probe(w, safety, stats)
    return at
