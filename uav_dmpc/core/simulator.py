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

``drop_rate`` loses that fraction of the plans between UAVs (seeded), as bringup --drop-rate does
in real time, by the agents' rules: a missing plan is replaced by eq. (8)'s extrapolation of the
last one (flagged late), a neighbour silent for run.neighbour_timeout of the run's time is lost
(core.liveness) and is flown with again from the tick after its next plan comes (it rejoins).
"""
from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from .agent import TrackingAgent
from .config import SwarmConfig
from .controller import Solution
from .fleet import fleet, fly_plans, read_odometry, separable
from .liveness import Liveness, silence_limit
from .metrics import MetricsValue, SwarmEvaluator
from .plan import Plan
from .records import RunRecord
from .workers import Links, LocalAgents, TickJob, WorkerAgents

TickCallback = Callable[[int, dict[int, Plan], MetricsValue], None]


@dataclass
class SimResult:
    record: RunRecord
    plans: dict[int, dict[int, Plan]] = field(default_factory=dict)   # tick -> {uav_id: Plan}, the leader as 0
    metrics: dict[int, MetricsValue] = field(default_factory=dict)


def death_problem(cfg: SwarmConfig, uav: int, tick: int) -> str | None:
    """Why UAV ``uav`` cannot die at ``tick`` of this run (sim --inject-crash), or None."""
    if uav not in cfg.ids or not 0 <= tick <= cfg.ticks:
        return f'no tracking UAV {uav} or tick {tick} in this run (UAVs 1..{len(cfg.ids)}, ticks 0..{cfg.ticks})'
    return None


@dataclass(frozen=True)
class _Scoring:
    """A tick flown, not yet scored: its plans and the true states the metrics take."""

    tick: int
    plans: dict[int, Plan]
    leader: Plan
    scored: dict[int, np.ndarray]     # the true states of the UAVs the metrics count (not lost)
    truth: dict[int, np.ndarray]      # every vehicle's, for the record


class Simulator:
    def __init__(self, cfg: SwarmConfig, deaths: Mapping[int, int] | None = None, drop_rate: float = 0.0,
                 drop_seed: int = 0, jobs: int = 1) -> None:
        """``jobs``: worker processes that solve the agents (core.workers; 1: this process), the same run."""
        self.cfg = cfg
        if jobs < 1:
            raise ValueError(f'jobs must be >= 1, got {jobs}')
        if not 0.0 <= drop_rate < 1.0:
            raise ValueError(f'a drop rate must be in [0, 1), got {drop_rate}')
        self.deaths = dict(deaths or {})   # uav -> the tick at which its process dies, before planning it
        for uav, tick in self.deaths.items():
            problem = death_problem(cfg, uav, tick)
            if problem:
                raise ValueError(f'a death of UAV {uav} at tick {tick}: {problem}')
        self.leader = cfg.leader()
        # who each node still waits for, as the nodes decide it, on the run's time (k dt): at --rate max
        # only the dead are lost; with lost plans (real time) also a neighbour silent for its timeout
        limit = silence_limit(cfg, 'realtime' if drop_rate else 'max')
        # the agents' links lose plans from the agents' own generators (ros.agent_node), seeded by the
        # seed and the receiving UAV; each agent's exchange of plans is its process's (core.workers.Seat)
        # with --jobs, a worker flies its agents' vehicles itself where each vehicle flies alone (core.fleet)
        own = jobs > 1 and separable(cfg.plant)
        self.crew: LocalAgents | WorkerAgents = (LocalAgents(cfg, limit, drop_rate, drop_seed) if jobs == 1
                                                 else WorkerAgents(cfg, jobs, limit, drop_rate, drop_seed, own))
        # the agents themselves, in this process only (jobs = 1)
        self.agents: dict[int, TrackingAgent] = self.crew.agents if isinstance(self.crew, LocalAgents) else {}
        self.ids = cfg.ids
        here = self.crew.here.agents if isinstance(self.crew, WorkerAgents) and own else cfg.ids
        # the vehicles this process flies: every one, or its agents' (the workers fly theirs)
        self.vehicles = fleet(cfg.plant, {u.id: u.initial_state for u in cfg.uavs if u.id in here}, cfg.dt)
        self.evaluator = SwarmEvaluator(cfg)
        self.scored = Liveness(cfg.ids, limit)
        self.drop_rate = drop_rate
        self.links: dict[int, Links] = {}   # every agent's, once run() has flown its last tick (jobs > 1)
        self.partial_record = RunRecord(cfg.dt)   # the ticks completed so far, even if interrupted
        self.wall_time: float | None = None      # s, of the last run()

    def record_solves(self) -> list[tuple[int, tuple[Any, ...], Solution]]:
        """A list that fills, as the run goes, with (uav_id, solve arguments, Solution) of every local solve."""
        if not self.agents:
            raise ValueError('the solves of worker processes (jobs > 1) are not recorded here')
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
        try:
            self._fly(ticks, result, on_tick)
        finally:
            self.crew.close()
        self.wall_time = time.perf_counter() - start
        return result

    def _fly(self, ticks: int, result: SimResult, on_tick: TickCallback | None) -> None:
        # tick k's metrics and record are taken while the agents solve tick k + 1 (in the workers, with
        # --jobs): nothing of the next tick depends on them, and the workers would wait for them otherwise.
        # The leader and who flies are known a tick ahead (neither depends on the agents): a worker that
        # flies its own vehicles is sent tick k + 1 as soon as this process's agents have flown tick k
        scoring: _Scoring | None = None
        flown = -1
        ahead: tuple[Plan, TickJob] | None = self._job(0, ticks)
        try:
            for k in range(ticks + 1):
                assert ahead is not None
                leader_plan, job = ahead
                plans = {0: leader_plan}
                truth = {i: x.copy() for i, x in self.vehicles.state.items()}
                for uav, how in job.deaths:     # every node hears of it (bringup's /swarm/exits)
                    self.scored.died(uav, how)
                # Algorithm 1, step (2): all solve (step (1), the exchange of tick k-1's plans, is the crew's)
                self.crew.send(replace(job, odometry=read_odometry(self.vehicles, job.flying)))
                if scoring is not None:
                    self._score(scoring, result, on_tick)
                    scoring = None
                self.leader.advance()
                ahead = self._job(k + 1, ticks) if k < ticks else None
                plans.update(self.crew.collect(ahead[1] if ahead else None))   # each flies its own x*(1|k) too
                truth.update(self.crew.truth)
                self.scored.newly_lost(k * self.cfg.dt, [i for i in self.scored.alive() if i not in plans], k)
                scoring = _Scoring(k, plans, leader_plan, {i: truth[i] for i in self.scored.alive()}, truth)
                fly_plans(self.vehicles, plans)     # step (3), this process's vehicles
                flown = k
            self.links = self.crew.finish(flown)
        finally:        # the last tick, or the one flown when a stop came: in the record all the same
            if scoring is not None:
                self._score(scoring, result, on_tick)

    def _job(self, k: int, ticks: int) -> tuple[Plan, TickJob]:
        """The leader's plan of tick k and tick k's job but the odometry: known before tick k - 1 is flown.

        The job's deaths: the processes that die at tick k.
        """
        leader_plan = self.leader.plan(k)
        deaths = [(uav, f'died at tick {k}') for uav, tick in self.deaths.items() if tick == k]
        flying = tuple(i for i in self.ids if self.deaths.get(i, ticks + 1) > k)
        return leader_plan, TickJob(k, leader_plan.states, {}, deaths, flying=flying)

    def _score(self, scoring: _Scoring, result: SimResult, on_tick: TickCallback | None) -> None:
        """A tick's metrics, its rows in the record, and the on_tick callback."""
        k, plans = scoring.tick, scoring.plans
        value = self.evaluator.evaluate(scoring.leader.state, scoring.scored, k, scoring.leader.states)
        for i, p in plans.items():
            result.record.add_plan(p, scoring.truth.get(i))
        result.record.add_metrics(k, value)
        result.plans[k] = plans
        result.metrics[k] = value
        if on_tick:
            on_tick(k, plans, value)

    @property
    def neighbours(self) -> dict[int, Liveness]:
        """Each agent's view of its neighbours (core.liveness): live with jobs = 1, after run() with more."""
        if isinstance(self.crew, LocalAgents):
            return {i: seat.liveness for i, seat in self.crew.seats.items()}
        return {i: links.liveness for i, links in self.links.items()}

    @property
    def injected_drops(self) -> int:
        """The neighbour plans the drop rate threw away so far (jobs > 1: after run())."""
        if isinstance(self.crew, LocalAgents):
            return sum(seat.injected_drops for seat in self.crew.seats.values())
        return sum(links.injected_drops for links in self.links.values())

    def link_summary(self) -> str:
        """'N neighbour plans lost to the drop rate; neighbours lost 3 times, rejoined 2' (or '')."""
        events = [e for live in self.neighbours.values() for e in live.events]
        lost = sum(1 for e in events if e[2] == 'lost')
        back = sum(1 for e in events if e[2] == 'rejoined')
        parts = [f'{self.injected_drops} neighbour plans lost to the drop rate'] if self.drop_rate else []
        if lost:
            parts.append(f'neighbours lost {lost} times, rejoined {back}')
        return '; '.join(parts)
