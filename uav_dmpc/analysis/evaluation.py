"""The paper's evaluation (eqs. 15-24) of any swarm, from a bag of its vehicles' odometry.

The bag may come from anywhere (another controller, a real flight, this package): only
nav_msgs/Odometry on one topic per UAV is read, by header stamp. The swarm is sampled every
dt of the configuration from the first moment every UAV has reported to the last: each
UAV's state at a sample time is interpolated linearly between its two reports around it
(none more than ``max_gap`` away: a UAV not heard from near a sample is absent from it, and
the metrics count the UAVs present). The tracked UAV 0 must be present for a sample to be
scored.
"""
from __future__ import annotations

import bisect
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ..core.config import SwarmConfig
from ..core.errors import BagError, InputError
from ..core.metrics import SwarmEvaluator
from ..core.records import RunRecord, TrajectoryRow
from ..ros.conversions import odometry_to_state, stamp_ns
from ..ros.interface import ODOMETRY_TYPE
from ..storage.bag import deserialize, read_bag
from ..storage.runs import Run

DEFAULT_PATTERN = '/uav{i}/odom'


def topic_names(cfg: SwarmConfig, pattern: str) -> dict[str, int]:
    """Topic -> UAV id for UAV 0 and every tracking UAV; InputError if ``pattern`` has no {i}."""
    if '{i}' not in pattern:
        raise InputError(f"--odom-topic must contain {{i}} (the UAV id), got {pattern!r}")
    return {pattern.replace('{i}', str(i)): i for i in (0, *cfg.ids)}


def read_odometry(path: str | Path, topics: Mapping[str, int]) -> dict[int, list[tuple[int, np.ndarray]]]:
    """UAV -> its (stamp ns, x) reports in stamp order; BagError if a UAV has none."""
    reports: dict[int, list[tuple[int, np.ndarray]]] = {i: [] for i in topics.values()}
    for topic, msgtype, _, raw in read_bag(path, set(topics)):
        if msgtype != ODOMETRY_TYPE:
            raise BagError(f'{path}: {topic} holds {msgtype}, not {ODOMETRY_TYPE}')
        msg = deserialize(raw, msgtype)
        try:
            reports[topics[topic]].append((stamp_ns(msg.header.stamp), odometry_to_state(msg)))
        except ValueError:
            continue          # a report that is not finite tells nothing
    silent = [f'uav{i}' for i, r in sorted(reports.items()) if not r]
    if silent:
        names = {i: t for t, i in topics.items()}
        raise BagError(f'{path}: no odometry of {", ".join(silent)} (looked on '
                       f'{", ".join(names[int(s[3:])] for s in silent)})')
    for r in reports.values():
        r.sort(key=lambda item: item[0])
    return reports


def state_at(reports: list[tuple[int, np.ndarray]], t: int, max_gap: int) -> np.ndarray | None:
    """The state at ``t`` interpolated between the reports around it, or None if none is within ``max_gap``."""
    stamps = [s for s, _ in reports]
    j = bisect.bisect_left(stamps, t)
    if j < len(stamps) and stamps[j] == t:
        return reports[j][1]
    if j == 0 or j == len(stamps):
        return None
    (t0, x0), (t1, x1) = reports[j - 1], reports[j]
    if t - t0 > max_gap or t1 - t > max_gap:
        return None
    w = (t - t0) / (t1 - t0)
    return np.asarray((1.0 - w) * x0 + w * x1)


def evaluate(path: str | Path, cfg: SwarmConfig, pattern: str = DEFAULT_PATTERN, max_gap: float = 1.0,
             label: str | None = None) -> Run:
    """The run of a bag of odometry: a row per UAV and sample, the metrics of every sample with UAV 0."""
    reports = read_odometry(path, topic_names(cfg, pattern))
    dt_ns = round(cfg.dt * 1e9)
    start = max(r[0][0] for r in reports.values())
    end = min(r[-1][0] for r in reports.values())
    if end < start:
        raise BagError(f'{path}: the UAVs never all reported at the same time (no common time span)')
    gap = round(max_gap * 1e9)
    evaluator = SwarmEvaluator(cfg)
    record = RunRecord(cfg.dt)
    samples = (end - start) // dt_ns + 1
    for k in range(samples):
        t = start + k * dt_ns
        states = {i: x for i, r in reports.items() if (x := state_at(r, t, gap)) is not None}
        for i, x in sorted(states.items()):
            nxt = state_at(reports[i], t + dt_ns, gap)
            u = (nxt[3:] - x[3:]) / cfg.dt if nxt is not None else np.zeros(3)   # the acceleration flown
            px, py, pz, vx, vy, vz = (float(v) for v in x)
            ux, uy, uz = (float(v) for v in u)
            record.trajectories.append(TrajectoryRow(k, k * cfg.dt, i, px, py, pz, vx, vy, vz, ux, uy, uz,
                                                     'observed'))
        tracking = {i: x for i, x in states.items() if i}
        if 0 in states and tracking:
            record.add_metrics(k, evaluator.evaluate(states[0], tracking, k))
    return Run(label or Path(path).name, cfg, record)
