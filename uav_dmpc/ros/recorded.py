"""A finished run read back from its rosbag2 bag or its run folder.

A bag is decoded through the run's interface (no rclpy needed); its recorded metrics can be
checked against the ones recomputed from its states.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..core.config import SwarmConfig
from ..core.errors import BagError, InputError
from ..core.metrics import MetricsValue, SwarmEvaluator
from ..core.plan import Plan
from ..core.records import RunRecord
from ..core.ticks import TickClock
from ..storage.bag import deserialize, is_bag, read_bag
from ..storage.runs import Run, load_folder
from . import interface
from .conversions import msg_to_config, msg_to_metrics, msg_to_plan, odometry_to_state, stamp_ns


def load_bag(path: str | Path, label: str | None = None) -> Run:
    """The run of a bag: its configuration, its plans, and metrics recomputed from the recorded states.

    The states are the vehicles' true ones where the bag has them (/uav{i}/ground_truth of the
    built-in world), as the metrics node scored them; else the x(k) of each plan.
    """
    config: SwarmConfig | None = None
    plans_by_tick: dict[int, dict[int, Plan]] = {}
    recorded_metrics: dict[int, MetricsValue] = {}
    truths: list[tuple[int, int, np.ndarray]] = []   # (uav, stamp ns, x)
    clock: TickClock | None = None
    for topic, msgtype, _, raw in read_bag(path):
        if interface.is_topic(topic, interface.CONFIG):
            config = msg_to_config(deserialize(raw, msgtype), f'{path} {topic}')
        elif msgtype == interface.TRAJECTORY_TYPE:
            m = deserialize(raw, msgtype)
            p = msg_to_plan(m)
            plans_by_tick.setdefault(p.tick, {})[p.uav_id] = p
            if p.uav_id == 0 and clock is None:
                clock = TickClock.from_stamp(m.dt, p.tick, stamp_ns(m.header.stamp))
        elif msgtype == interface.ODOMETRY_TYPE and topic.endswith('/ground_truth'):
            m = deserialize(raw, msgtype)
            uav = int(topic.rsplit('/', 2)[-2][3:])
            truths.append((uav, stamp_ns(m.header.stamp), odometry_to_state(m)))
        elif msgtype == interface.METRICS_TYPE:
            m = deserialize(raw, msgtype)
            recorded_metrics[int(m.tick)] = msg_to_metrics(m)
    if config is None:
        raise BagError(f'{path}: the bag has no /swarm/config message (not a uav_dmpc run?)')
    truth: dict[tuple[int, int], np.ndarray] = {}
    if clock is not None:
        for uav, stamp, x in truths:
            truth[(round(clock.offset(stamp)), uav)] = x
    evaluator = SwarmEvaluator(config)
    record = RunRecord(config.dt)
    for tick in sorted(plans_by_tick):
        for i, p in plans_by_tick[tick].items():
            record.add_plan(p, truth.get((tick, i)) if i else None)
        states = {i: truth.get((tick, i), p.state) for i, p in plans_by_tick[tick].items() if i}
        if 0 in plans_by_tick[tick] and states:
            record.add_metrics(tick, evaluator.evaluate(plans_by_tick[tick][0].state, states, tick,
                                                      plans_by_tick[tick][0].states))
    return Run(label or Path(path).name, config, record, recorded_metrics, plans_by_tick)


def load_run(path: str | Path, label: str | None = None) -> Run:
    """A run from a bag or from a run folder (trajectories.csv, metrics.csv, config.yaml)."""
    path = Path(path)
    if not path.exists():
        raise InputError(f'{path}: no such bag or folder')
    return load_bag(path, label) if is_bag(path) else load_folder(path, label)


@dataclass
class MetricsComparison:
    """Where the metrics recomputed from a bag's states differ from the ones published live."""

    lines: list[str] = field(default_factory=list)
    disagreements: int = 0


def compare_recorded_metrics(run: Run, tolerance: float) -> MetricsComparison:
    recomputed = {r.tick: r for r in run.metrics()}
    out = MetricsComparison()
    missing = sorted(set(recomputed) ^ set(run.recorded_metrics))
    if missing:
        out.lines.append(f'  ticks in only one of recorded / recomputed: {missing[:10]}'
                         f'{" ..." if len(missing) > 10 else ""}')
        out.disagreements += len(missing)
    for name in MetricsValue.FIELDS:
        diffs = [abs(getattr(recomputed[t], name) - getattr(v, name)) for t, v in run.recorded_metrics.items()
                 if t in recomputed and getattr(recomputed[t], name) != getattr(v, name)]
        worst = max(diffs, default=0.0)
        if worst > tolerance:
            count = sum(d > tolerance for d in diffs)
            out.disagreements += count
            out.lines.append(f'  {name}: differs by up to {worst:.3g} at {count} ticks')
    return out
