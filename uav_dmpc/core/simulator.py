"""The whole swarm in one process, with the synchronous scheme of Algorithm 1.

At every tick k all UAVs take x_i(k) from their vehicle's odometry, solve from the
leader's tick-k prediction and their neighbours' tick k-1 plans (eq. 8), then their
vehicles fly u*(0|k) (core.plant). This is the reference the distributed run must
reproduce. The record and the metrics hold the vehicles' true states.
"""
from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from .agent import TrackingAgent
from .config import SwarmConfig
from .controller import Solution
from .fleet import fleet
from .leader import Leader
from .metrics import MetricsValue, SwarmEvaluator
from .neighbours import NeighbourBook
from .plan import Plan
from .records import RunRecord

TickCallback = Callable[[int, dict[int, Plan], MetricsValue], None]


@dataclass
class SimResult:
    record: RunRecord
    plans: dict[int, dict[int, Plan]] = field(default_factory=dict)   # tick -> {uav_id: Plan}, the leader as 0
    metrics: dict[int, MetricsValue] = field(default_factory=dict)


class Simulator:
    def __init__(self, cfg: SwarmConfig) -> None:
        self.cfg = cfg
        self.leader = Leader(cfg.leader_initial_state, cfg.dt, cfg.horizon)
        self.agents = {u.id: TrackingAgent(cfg, u.id) for u in cfg.uavs}
        self.vehicles = fleet(cfg.plant, {u.id: u.initial_state for u in cfg.uavs}, cfg.dt)
        self.books = {i: NeighbourBook({j: cfg.uav(j).initial_state for j in a.neighbour_ids}, cfg.dt, cfg.horizon)
                      for i, a in self.agents.items()}
        self.evaluator = SwarmEvaluator(cfg)
        self.partial_record = RunRecord(cfg.dt)   # the ticks completed so far, even if interrupted
        self.wall_time: float | None = None      # s, of the last run()

    def record_solves(self) -> list[tuple[int, tuple[Any, ...], Solution]]:
        """A list that fills, as the run goes, with (uav_id, solve arguments, Solution) of every local solve."""
        log: list[tuple[int, tuple[Any, ...], Solution]] = []
        for i, agent in self.agents.items():
            solve = agent.mpc.solve

            def recording(*args: Any, _solve: Callable[..., Solution] = solve, _i: int = i) -> Solution:
                sol = _solve(*args)
                log.append((_i, args, sol))
                return sol
            agent.mpc.solve = recording   # type: ignore[method-assign,assignment]
        return log

    def run(self, ticks: int | None = None, on_tick: TickCallback | None = None) -> SimResult:
        """Fly ticks 0..K (K = cfg.ticks unless given); ``on_tick(k, plans, metrics)`` after each."""
        ticks = self.cfg.ticks if ticks is None else ticks
        result = SimResult(self.partial_record)
        start = time.perf_counter()
        for k in range(ticks + 1):
            leader_plan = self.leader.plan(k)
            plans = {0: leader_plan}
            truth = {i: x.copy() for i, x in self.vehicles.state.items()}
            for i, agent in self.agents.items():           # Algorithm 1, step (2): all solve
                agent.observe(self.vehicles.odometry(i))
                book = self.books[i]
                assumed = {j: book.assumed(j, k)[0] for j in agent.neighbour_ids}
                heard = [book.leader_estimate(j, k) for j in agent.neighbour_ids]
                plans[i] = agent.plan(k, leader_plan.states, assumed, heard=heard)
            for i, agent in self.agents.items():           # step (1) of the next tick: exchange plans
                for j in agent.neighbour_ids:
                    self.books[i].receive(j, k, plans[j].states, plans[j].leader_estimate)
            value = self.evaluator.evaluate(leader_plan.state, truth)
            for i, p in plans.items():
                result.record.add_plan(p, truth.get(i))
            result.record.add_metrics(k, value)
            result.plans[k] = plans
            result.metrics[k] = value
            if on_tick:
                on_tick(k, plans, value)
            # step (3): the vehicles fly u*(0|k) (a quadrotor from its plan's x*(0|k))
            self.vehicles.step({i: plans[i].applied_input for i in self.agents},
                               {i: plans[i].state for i in self.agents})
            for agent in self.agents.values():
                agent.advance()
            self.leader.advance()
        self.wall_time = time.perf_counter() - start
        return result
