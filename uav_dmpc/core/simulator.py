"""The whole swarm in one process, with the synchronous scheme of Algorithm 1.

At every tick k all UAVs take x_i(k) from their vehicle's odometry, solve from the
leader's tick-k prediction and their neighbours' tick k-1 plans (eq. 8), then their
vehicles fly u*(0|k) (core.plant). This is the reference the distributed run must
reproduce. The record and the metrics hold the vehicles' true states.

``deaths`` flies what a --rate max bringup does when an agent's process dies (bringup
--inject-crash UAV:TICK): the UAV sends no plan from that tick on, and each node loses it by the
nodes' own rule (core.liveness: a dead UAV is lost once it is behind): its neighbours re-plan
without it from the tick that needs its missing plan, the metrics score the others from its
tick, and its vehicle flies u = 0 (the world's command for a lost UAV).
"""
from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .agent import TrackingAgent
from .config import SwarmConfig
from .controller import Solution
from .fleet import fleet
from .leader import Leader
from .liveness import Liveness, silence_limit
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
    def __init__(self, cfg: SwarmConfig, deaths: Mapping[int, int] | None = None) -> None:
        self.cfg = cfg
        self.deaths = dict(deaths or {})   # uav -> the tick at which its process dies, before planning it
        for uav, tick in self.deaths.items():
            if uav not in cfg.ids or not 0 <= tick <= cfg.ticks:
                raise ValueError(f'a death of UAV {uav} at tick {tick}: no such UAV or tick in {cfg.source}')
        self.leader = Leader(cfg.leader_initial_state, cfg.dt, cfg.horizon)
        self.agents = {u.id: TrackingAgent(cfg, u.id) for u in cfg.uavs}
        self.vehicles = fleet(cfg.plant, {u.id: u.initial_state for u in cfg.uavs}, cfg.dt)
        self.books = {i: NeighbourBook({j: cfg.uav(j).initial_state for j in a.neighbour_ids}, cfg.dt, cfg.horizon)
                      for i, a in self.agents.items()}
        self.evaluator = SwarmEvaluator(cfg)
        # who each node still waits for, as the nodes decide it (the time is the tick: only the dead are lost)
        limit = silence_limit(cfg, 'max') / cfg.dt
        self.neighbours = {i: Liveness(a.neighbour_ids, limit) for i, a in self.agents.items()}
        self.scored = Liveness(cfg.ids, limit)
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
            self.announce_deaths(k)
            flying = {i: a for i, a in self.agents.items() if self.deaths.get(i, ticks + 1) > k}
            for i, agent in flying.items():                # Algorithm 1, step (2): all solve
                agent.observe(self.vehicles.odometry(i))
                book = self.books[i]
                self.lose_neighbours(i, k)
                assumed = {j: book.assumed(j, k)[0] for j in agent.neighbour_ids}
                heard = [book.leader_estimate(j, k) for j in agent.neighbour_ids]
                plans[i] = agent.plan(k, leader_plan.states, assumed, heard=heard)
            for i, agent in flying.items():                # step (1) of the next tick: exchange plans
                for j in agent.neighbour_ids:
                    if j in plans:
                        self.books[i].receive(j, k, plans[j].states, plans[j].leader_estimate)
            self.scored.newly_lost(k, [i for i in self.scored.alive() if i not in plans], k)
            value = self.evaluator.evaluate(leader_plan.state, {i: truth[i] for i in self.scored.alive()})
            for i, p in plans.items():
                result.record.add_plan(p, truth.get(i))
            result.record.add_metrics(k, value)
            result.plans[k] = plans
            result.metrics[k] = value
            if on_tick:
                on_tick(k, plans, value)
            # step (3): the vehicles fly u*(0|k) (a quadrotor from its plan's x*(0|k))
            self.vehicles.step({i: plans[i].applied_input if i in plans else np.zeros(3) for i in self.agents},
                               {i: plans[i].state if i in plans else None for i in self.agents})
            for agent in flying.values():
                agent.advance()
            self.leader.advance()
        self.wall_time = time.perf_counter() - start
        return result

    def announce_deaths(self, k: int) -> None:
        """The processes that die at tick k: every node hears of it (bringup's /swarm/exits)."""
        for uav, tick in self.deaths.items():
            if tick == k:
                for liveness in (*self.neighbours.values(), self.scored):
                    liveness.died(uav, f'died at tick {k}')

    def lose_neighbours(self, i: int, k: int) -> None:
        """Agent i re-plans without the neighbours whose tick k-1 plan it waits for and that are lost."""
        missing = [j for j in self.agents[i].neighbour_ids if self.deaths.get(j, k) <= k - 1]
        for j in self.neighbours[i].newly_lost(k, missing, k - 1):
            self.agents[i].drop_neighbour(j)
            self.books[i].forget(j)
