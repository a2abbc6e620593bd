"""The run records shared by the simulator, bringup and export: trajectories.csv and metrics.csv.

Floats are written with repr() so a CSV reads back to the very same float64 values.
"""
import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .metrics import MetricsValue
from .plan import REFERENCE

TRAJECTORY_COLUMNS = ('tick', 't', 'uav', 'px', 'py', 'pz', 'vx', 'vy', 'vz', 'ux', 'uy', 'uz',
                      'status', 'solve_time')
METRICS_COLUMNS = ('tick', 't') + MetricsValue.FIELDS


def _fmt(x):
    if isinstance(x, (int, np.integer)) and not isinstance(x, bool):
        return str(int(x))
    if isinstance(x, str):
        return x
    x = float(x)
    return repr(x) if math.isfinite(x) else ('inf' if x > 0 else '-inf' if x < 0 else 'nan')


def trajectory_row(plan, dt):
    """One row of trajectories.csv for a plan (x(k) and u*(0|k); the leader's input is 0)."""
    x = plan.state
    u = plan.applied_input if plan.status != REFERENCE else np.zeros(3)
    return (plan.tick, plan.tick * dt, plan.uav_id, *x, *u, plan.status, plan.solve_time)


def metrics_row(tick, dt, value):
    return (tick, tick * dt, *(getattr(value, f) for f in MetricsValue.FIELDS))


@dataclass
class RunRecord:
    """The rows of one run, in memory."""

    dt: float
    trajectories: list
    metrics: list

    @classmethod
    def empty(cls, dt):
        return cls(dt, [], [])

    def add_plan(self, plan):
        self.trajectories.append(trajectory_row(plan, self.dt))

    def add_metrics(self, tick, value):
        self.metrics.append(metrics_row(tick, self.dt, value))

    @classmethod
    def read(cls, folder, dt):
        """The rows of trajectories.csv and metrics.csv in ``folder``."""
        folder = Path(folder)
        return cls(dt, [tuple(r[c] for c in TRAJECTORY_COLUMNS) for r in read_csv(folder / 'trajectories.csv')],
                   [tuple(r[c] for c in METRICS_COLUMNS) for r in read_csv(folder / 'metrics.csv')])

    def write(self, out_dir):
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        rows = sorted(self.trajectories, key=lambda r: (r[0], r[2]))
        _write(out / 'trajectories.csv', TRAJECTORY_COLUMNS, rows)
        _write(out / 'metrics.csv', METRICS_COLUMNS, sorted(self.metrics, key=lambda r: r[0]))
        return out


def _write(path, columns, rows):
    tmp = path.with_name(path.name + '.part')
    with open(tmp, 'w', newline='') as f:
        w = csv.writer(f, lineterminator='\n')
        w.writerow(columns)
        for row in rows:
            w.writerow([_fmt(x) for x in row])
    tmp.replace(path)


def read_csv(path):
    """A CSV of this module as a list of dicts with numbers parsed (status stays text)."""
    with open(path, newline='') as f:
        out = []
        for row in csv.DictReader(f):
            parsed = {}
            for k, v in row.items():
                if k == 'status':
                    parsed[k] = v
                elif k in ('tick', 'uav'):
                    parsed[k] = int(v)
                else:
                    parsed[k] = float(v)
            out.append(parsed)
        return out
