"""The rows of a run, in memory: one per UAV and tick, and one of metrics per tick.

The simulator, the metrics node and the bag reader fill a RunRecord; ``storage.records``
writes and reads it as trajectories.csv and metrics.csv.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from .metrics import MetricsValue
from .plan import REFERENCE, Plan


class TrajectoryRow(NamedTuple):
    """One UAV at one tick: x(k) and the input u*(0|k) flown from it (the leader's is 0)."""

    tick: int
    t: float
    uav: int
    px: float
    py: float
    pz: float
    vx: float
    vy: float
    vz: float
    ux: float
    uy: float
    uz: float
    status: str
    slack_speed: float = 0.0       # Plan.slack (a record written before soft constraints has none: 0)
    slack_height: float = 0.0
    slack_inter_uav: float = 0.0
    slack_obstacle: float = 0.0
    d_hat_x: float = 0.0           # Plan.disturbance, m/s^2 (estimation.disturbance; 0 without, or in an older record)
    d_hat_y: float = 0.0
    d_hat_z: float = 0.0
    solve_time: float = 0.0        # s, wall clock: the one column two runs of the same numbers differ in (last)

    @property
    def slack(self) -> tuple[float, float, float, float]:
        return (self.slack_speed, self.slack_height, self.slack_inter_uav, self.slack_obstacle)

    @property
    def disturbance(self) -> np.ndarray:
        return np.array([self.d_hat_x, self.d_hat_y, self.d_hat_z])

    @property
    def position(self) -> np.ndarray:
        return np.array([self.px, self.py, self.pz])

    @property
    def velocity(self) -> np.ndarray:
        return np.array([self.vx, self.vy, self.vz])


class MetricsRow(NamedTuple):
    """The metrics of one tick (the fields of MetricsValue, without num_uavs)."""

    tick: int
    t: float
    velocity_consistency: float
    position_matching: float
    communication_equilibrium: float
    safety: float
    velocity_alignment_baseline: float
    position_matching_baseline: float
    min_inter_uav_distance: float
    min_obstacle_distance: float


class NodeCounts(NamedTuple):
    """What one node of a distributed run counted (its DONE AgentStatus): a row of nodes.csv."""

    node: str
    fallbacks: int = 0          # ticks flown on the shifted previous plan
    late_plans: int = 0         # neighbour plans taken after the deadline (extrapolated, eq. 8)
    stale_ticks: int = 0        # ticks flown on stale odometry
    held_ticks: int = 0         # the world's vehicle-ticks on a held command
    coasted_ticks: int = 0      # ticks flown on the previous plan, unsolved
    injected_drops: int = 0     # neighbour plans thrown away for --drop-rate
    dropped: int = 0            # invalid messages dropped (by sender and kind: drops.csv)
    lost: int = 0               # UAVs it flew on without at its end


class RunTiming(NamedTuple):
    """Where a distributed run's wall time went: timing.csv (one row)."""

    processes: int
    startup_s: float            # bringup's start to tick 0 (processes, imports, discovery, READY)
    ticking_s: float            # tick 0 to the run's end, shut-down included
    span_s: float               # the leader's tick 0 to its last tick's publication


class DropRow(NamedTuple):
    """Invalid messages one node dropped from one sender for one reason: a row of drops.csv."""

    node: str
    sender: str
    kind: str                   # ros.validation.DropKind's label: run_id, tick, not-finite, ...
    messages: int


TRAJECTORY_COLUMNS: tuple[str, ...] = TrajectoryRow._fields
METRICS_COLUMNS: tuple[str, ...] = MetricsRow._fields


def trajectory_row(plan: Plan, dt: float, state: np.ndarray | None = None) -> TrajectoryRow:
    """The row of a plan: x(k) (``state``: the vehicle's true one, when known) and u*(0|k) (the leader's is 0)."""
    x = plan.state if state is None else state
    u = plan.applied_input if plan.status != REFERENCE else np.zeros(3)
    return TrajectoryRow(plan.tick, plan.tick * dt, plan.uav_id, x[0], x[1], x[2], x[3], x[4], x[5], u[0], u[1], u[2],
                         plan.status, *plan.slack, *plan.disturbance, plan.solve_time)


def metrics_row(tick: int, dt: float, value: MetricsValue) -> MetricsRow:
    return MetricsRow(tick, tick * dt, *(getattr(value, f) for f in MetricsValue.FIELDS))


@dataclass
class RunRecord:
    """The rows of one run, in the order they were added."""

    dt: float
    trajectories: list[TrajectoryRow] = field(default_factory=list)
    metrics: list[MetricsRow] = field(default_factory=list)

    def add_plan(self, plan: Plan, state: np.ndarray | None = None) -> None:
        self.trajectories.append(trajectory_row(plan, self.dt, state))

    def add_metrics(self, tick: int, value: MetricsValue) -> None:
        self.metrics.append(metrics_row(tick, self.dt, value))

    def sorted_trajectories(self) -> list[TrajectoryRow]:
        """By tick, then UAV (the leader 0 first)."""
        return sorted(self.trajectories, key=lambda r: (r.tick, r.uav))

    def sorted_metrics(self) -> list[MetricsRow]:
        return sorted(self.metrics, key=lambda r: r.tick)
