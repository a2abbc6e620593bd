"""A finished run, from a rosbag2 bag or from a folder of trajectories.csv / metrics.csv / config.yaml."""
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .core.metrics import MetricsValue, SwarmEvaluator
from .core.parameters import config_from_text
from .core.plan import STATUS_NAMES, Plan
from .core.records import METRICS_COLUMNS, TRAJECTORY_COLUMNS, RunRecord


@dataclass
class Run:
    label: str
    cfg: object
    record: RunRecord
    recorded_metrics: dict = None   # tick -> MetricsValue as published on /swarm/metrics (bags only)

    def trajectories(self):
        return [dict(zip(TRAJECTORY_COLUMNS, r)) for r in sorted(self.record.trajectories, key=lambda r: (r[0], r[2]))]

    def metrics(self):
        return [dict(zip(METRICS_COLUMNS, r)) for r in sorted(self.record.metrics, key=lambda r: r[0])]


class RunError(ValueError):
    pass


def is_bag(path):
    return (Path(path) / 'metadata.yaml').exists()


def plan_from_bag(m):
    """A core Plan from a PredictedTrajectory deserialized by rosbags."""
    states = np.array([[p.x, p.y, p.z, v.x, v.y, v.z] for p, v in zip(m.positions, m.velocities)], dtype=float)
    inputs = np.array([[a.x, a.y, a.z] for a in m.accelerations], dtype=float).reshape(-1, 3)
    return Plan(uav_id=int(m.uav_id), tick=int(m.tick), states=states, inputs=inputs,
                status=STATUS_NAMES.get(int(m.status), 'unknown'), solver_status=m.solver_status,
                solve_time=float(m.solve_time), cost=float(m.cost), iterations=int(m.iterations),
                fallback_count=int(m.fallback_count))


def load_bag(path, label=None):
    """The run of a bag: its config, its plans, metrics recomputed from the recorded states."""
    from .bag import METRICS_TYPE, TRAJECTORY_TYPE, deserialize, read_bag
    from .ros import topics
    config, plans, recorded = None, {}, {}
    for topic, msgtype, _, raw in read_bag(path):
        if topic == topics.CONFIG:
            config = deserialize(raw, msgtype).data
        elif msgtype == TRAJECTORY_TYPE:
            p = plan_from_bag(deserialize(raw, msgtype))
            plans.setdefault(p.tick, {})[p.uav_id] = p
        elif msgtype == METRICS_TYPE:
            m = deserialize(raw, msgtype)
            recorded[int(m.tick)] = MetricsValue(**{f: float(getattr(m, f)) for f in MetricsValue.FIELDS},
                                                 num_uavs=int(m.num_uavs))
    if config is None:
        raise RunError(f'{path}: the bag has no /swarm/config message (not a uav_dmpc run?)')
    cfg = config_from_text(config, f'{path} /swarm/config')
    evaluator = SwarmEvaluator(cfg)
    record = RunRecord.empty(cfg.dt)
    for tick in sorted(plans):
        for p in plans[tick].values():
            record.add_plan(p)
        states = {i: p.state for i, p in plans[tick].items() if i}
        if 0 in plans[tick] and states:
            record.add_metrics(tick, evaluator.evaluate(plans[tick][0].state, states))
    return Run(label or Path(path).name, cfg, record, recorded)


def load_folder(path, label=None):
    path = Path(path)
    for name in ('trajectories.csv', 'metrics.csv', 'config.yaml'):
        if not (path / name).exists():
            raise RunError(f'{path}: no {name} (a run folder written by sim, bringup --out or export)')
    cfg = config_from_text((path / 'config.yaml').read_text(), str(path / 'config.yaml'))
    return Run(label or path.name, cfg, RunRecord.read(path, cfg.dt))


def load_run(path, label=None):
    path = Path(path)
    if not path.exists():
        raise RunError(f'{path}: no such bag or folder')
    return load_bag(path, label) if is_bag(path) else load_folder(path, label)


def write_run(run, out_dir):
    from .core.parameters import config_text
    out = run.record.write(out_dir)
    (out / 'config.yaml').write_text(config_text(run.cfg))
    return out
