"""The tracking agents of a simulation, solved in this process or spread over worker processes (sim --jobs N).

Algorithm 1 solves every agent's tick k from the leader's tick-k prediction and the neighbours'
tick k-1 plans, so the agents of a tick are independent. Each agent sits in one process with all
that is its own: its solvers, state, previous plan and estimator (TrackingAgent), and what it
knows of its neighbours (``Seat``: the plans received, eq. (8), who is lost and who rejoins, its
link's drop rate). A process is sent, per tick, its agents' odometry and the other processes'
plans its agents hear; it answers with its agents' plans. So the exchange of plans is done in
parallel too, and a worker runs the very calls the in-process agents run: a run with N workers
is the run with one, to 0 m.
"""
from __future__ import annotations

import multiprocessing as mp
import random
import signal
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from multiprocessing.connection import Connection
from multiprocessing.process import BaseProcess

import numpy as np

from .agent import TrackingAgent
from .config import SwarmConfig
from .controller import SolverShare
from .errors import RunFailed
from .fleet import fleet, fly_plans, read_odometry
from .liveness import Liveness
from .neighbours import NeighbourBook
from .plan import Plan
from .scheme import LeaderEstimate


@dataclass(frozen=True)
class Heard:
    """What a neighbour's plan carries to agent i: eq. (8)'s x*_j(.|k) and the relay scheme's leader estimate."""

    uav_id: int
    tick: int
    states: np.ndarray
    leader_estimate: LeaderEstimate

    @classmethod
    def of(cls, plan: Plan) -> Heard:
        return cls(plan.uav_id, plan.tick, plan.states, plan.leader_estimate)


@dataclass(frozen=True)
class Links:
    """An agent's links over a run: its neighbours' losses and rejoins, and the plans its drop rate threw away."""

    liveness: Liveness
    injected_drops: int


class Seat:
    """Agent i and what it knows of its neighbours, by ros.agent_node's rules (on_neighbour, watch_neighbours).

    ``limit``: s behind after which a neighbour is lost (core.liveness), on the run's time k dt;
    ``drop_rate``: the fraction of neighbour plans its links lose, from its own generator, seeded
    by the seed and the receiving UAV as the agent node's.
    """

    def __init__(self, cfg: SwarmConfig, agent: TrackingAgent, limit: float, drop_rate: float = 0.0,
                 drop_seed: int = 0) -> None:
        i = agent.uav_id
        self.agent, self.dt = agent, cfg.dt
        self.graph_neighbours = cfg.graph.neighbours(i)
        self.flying_with = self.graph_neighbours      # N_i less the lost neighbours
        self.book = NeighbourBook({j: cfg.uav(j).initial_state for j in self.flying_with}, cfg.dt, cfg.horizon)
        self.liveness = Liveness(self.flying_with, limit)
        self.rejoining: set[int] = set()              # back, not yet flown with
        self.drop_rate = drop_rate
        self.rng = random.Random(drop_seed * 1000 + i) if drop_rate else None
        self.injected_drops = 0

    def exchange(self, tick: int, plans: Mapping[int, Heard]) -> None:
        """Step (1) after agent i solved ``tick``: its old plans dropped, its neighbours' plans of ``tick`` received.

        A lost neighbour still sends: it may come back.
        """
        self.book.forget_before(tick)
        for j in self.graph_neighbours:
            plan = plans.get(j)
            if plan is not None:
                self.receive(plan)

    def receive(self, plan: Heard) -> None:
        """Neighbour j's plan arrives (or its link loses it)."""
        if self.rng is not None and self.rng.random() < self.drop_rate:
            self.injected_drops += 1
            return
        j, liveness, book = plan.uav_id, self.liveness, self.book
        liveness.heard(j)
        if j in liveness.lost:
            liveness.rejoin(j, plan.tick)
            book.follow(j, plan.tick, plan.states, plan.leader_estimate)
            self.rejoining.add(j)
        else:
            book.receive(j, plan.tick, plan.states, plan.leader_estimate)

    def lose_neighbours(self, tick: int) -> None:
        """Re-plan without the neighbours whose tick k-1 plan agent i waits for and that are lost."""
        book = self.book
        missing = [j for j in self.flying_with if not book.has(j, tick - 1)]
        for j in self.liveness.newly_lost(tick * self.dt, missing, tick - 1):
            self.flying_with = tuple(n for n in self.flying_with if n != j)
            book.forget(j)

    def take_back(self, tick: int) -> None:
        """Fly again with the rejoined neighbours whose plans serve tick k."""
        if not self.rejoining:      # most ticks
            return
        for j in sorted(self.rejoining):
            if self.book.serves(j, tick):
                self.rejoining.discard(j)
                back = {*self.flying_with, j}
                self.flying_with = tuple(n for n in self.graph_neighbours if n in back)

    def fly(self, tick: int, leader_states: np.ndarray, odometry: np.ndarray) -> Plan:
        """Agent i's tick k: x_i(k) from odometry, its neighbours now and eq. (8), (13)-(14) solved, u*(0|k) applied."""
        self.lose_neighbours(tick)
        self.take_back(tick)
        book, nbrs, agent = self.book, self.flying_with, self.agent
        agent.observe(odometry)
        agent.fly_with(nbrs)
        plan = agent.plan(tick, leader_states, {j: book.assumed(j, tick)[0] for j in nbrs},
                          heard=[book.leader_estimate(j, tick) for j in nbrs] if agent.relay else ())
        agent.advance()     # its own x*(1|k): the vehicles' step does not enter it
        return plan

    def links(self) -> Links:
        return Links(self.liveness, self.injected_drops)


@dataclass(frozen=True)
class TickJob:
    """Tick k for the agents of one process."""

    tick: int
    leader_states: np.ndarray
    odometry: Mapping[int, np.ndarray]    # the process's agents that fly tick k: their vehicles' odometry
    deaths: Sequence[tuple[int, str]]     # the UAVs whose process dies at tick k, and how (every node hears it)
    # tick k-1's plans of the other processes' agents that its agents hear (the crew's to fill)
    heard: Mapping[int, Heard] = field(default_factory=dict)
    # the UAVs of the run that fly tick k, in its order: a worker that flies its own vehicles
    # (core.fleet.separable) reads their odometry itself (``odometry`` is then empty)
    flying: Sequence[int] = ()


class LocalAgents:
    """The agents in this process: every one (jobs = 1), or this process's share."""

    def __init__(self, cfg: SwarmConfig, limit: float, drop_rate: float = 0.0, drop_seed: int = 0,
                 ids: Sequence[int] | None = None) -> None:
        share = SolverShare()     # this run's agents here build each shape of local problem once
        ids = cfg.ids if ids is None else ids
        self.seats = {i: Seat(cfg, TrackingAgent(cfg, i, share=share), limit, drop_rate, drop_seed) for i in ids}
        self.agents = {i: seat.agent for i, seat in self.seats.items()}
        self.hears = {j for seat in self.seats.values() for j in seat.graph_neighbours} - set(self.seats)
        self._flown: dict[int, Heard] = {}      # the plans of the last tick flown here, by the agents that flew it
        self._job: TickJob | None = None
        self.truth: dict[int, np.ndarray] = {}  # none: the vehicles fly in the simulator's process

    def send(self, job: TickJob) -> None:
        """Tick k's job: flown by ``collect``, here (in a worker process, the workers start on theirs now)."""
        self._job = job

    def collect(self, ahead: TickJob | None = None) -> dict[int, Plan]:
        """The plans of the job sent, in its order (``ahead``, the next job, is WorkerAgents')."""
        job = self._job
        assert job is not None, 'collect() before send()'
        self._job = None
        self._exchange(job.tick - 1, job.heard)
        for uav, how in job.deaths:
            for seat in self.seats.values():
                seat.liveness.died(uav, how)
        plans = {i: self.seats[i].fly(job.tick, job.leader_states, odometry) for i, odometry in job.odometry.items()}
        self._flown = {i: Heard.of(p) for i, p in plans.items()}
        return plans

    def _exchange(self, tick: int, heard: Mapping[int, Heard]) -> None:
        """Step (1) of the tick after ``tick``: the agents that flew it receive their neighbours' plans of it."""
        plans = {**heard, **self._flown}
        for i in self._flown:
            self.seats[i].exchange(tick, plans)

    def finish(self, tick: int, heard: Mapping[int, Heard] | None = None) -> dict[int, Links]:
        """After the last tick: its plans received as after any other, and every agent's links."""
        self._exchange(tick, heard or {})
        self._flown = {}
        return {i: seat.links() for i, seat in self.seats.items()}

    def close(self) -> None:
        """Nothing to stop."""


def _work(conn: Connection, cfg: SwarmConfig, limit: float, drop_rate: float, drop_seed: int,
          ids: Sequence[int], own_vehicles: bool) -> None:
    """A worker: its agents (and their vehicles if ``own_vehicles``), then messages until None.

    A TickJob -> ({i: Plan}, its vehicles' true states of the tick); (tick, heard) -> its agents' links.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)    # Ctrl-C is the simulator's: it stops its workers itself
    crew = LocalAgents(cfg, limit, drop_rate, drop_seed, ids)
    # its agents' vehicles fly here, as they would in the simulator's process (each on its own streams)
    vehicles = fleet(cfg.plant, {i: cfg.uav(i).initial_state for i in ids}, cfg.dt) if own_vehicles else None
    conn.send(sorted(crew.hears))
    while True:
        job = conn.recv()
        if job is None:
            return
        try:
            if isinstance(job, TickJob) and vehicles is not None:
                truth = {i: x.copy() for i, x in vehicles.state.items()}
                crew.send(replace(job, odometry=read_odometry(vehicles, job.flying)))
                plans = crew.collect()
                conn.send((plans, truth))
                fly_plans(vehicles, plans)    # after the answer: the next job may be on its way meanwhile
            elif isinstance(job, TickJob):
                crew.send(job)
                conn.send((crew.collect(), {}))
            else:
                conn.send(crew.finish(*job))
        except Exception as exc:   # noqa: BLE001 - the simulator raises it, with what it was
            tick = job.tick if isinstance(job, TickJob) else job[0]
            conn.send(RuntimeError(f'worker of UAVs {list(ids)}, tick {tick}: {type(exc).__name__}: {exc}'))


_LOOK = 1.0        # s between looks at a worker that has not answered yet: is it still alive?


def _ended(proc: BaseProcess) -> RunFailed:
    proc.join(timeout=_LOOK)
    return RunFailed(f'a simulator worker process ended unexpectedly (exit code {proc.exitcode})')


def _heard(plans: Mapping[int, Heard], ids: Iterable[int]) -> dict[int, Heard]:
    return {j: plans[j] for j in ids if j in plans}


class WorkerAgents:
    """The agents spread over ``jobs`` processes, UAV i to process i mod jobs.

    This process is one of them (it solves its share while the jobs - 1 workers solve theirs, and
    the simulator scores the tick before while they do: Simulator._fly). With ``own_vehicles``
    (core.fleet.separable) each worker flies its agents' vehicles itself and answers with their
    true states (``truth``); the simulator's process flies only its share's.
    """

    def __init__(self, cfg: SwarmConfig, jobs: int, limit: float, drop_rate: float = 0.0, drop_seed: int = 0,
                 own_vehicles: bool = False) -> None:
        context = mp.get_context('spawn')     # a clean interpreter: no solver or lock of this one inherited
        ids = list(cfg.ids)
        n = min(jobs, len(ids))
        # this process also scores every tick and the others wait for its plans: where the shares cannot be
        # even it takes a smaller one (one agent fewer than even measured no faster with 10 UAVs)
        own = ids[::n][:len(ids) // n]
        taken = set(own)
        rest = [i for i in ids if i not in taken]
        shares = [own, *(rest[w::n - 1] for w in range(n - 1))]
        self.here = LocalAgents(cfg, limit, drop_rate, drop_seed, shares[0])
        self.shares = shares[1:]
        self.own_vehicles = own_vehicles
        self.owner = {i: w for w, share in enumerate(self.shares) for i in share}
        self.conns: list[Connection] = []
        self.procs: list[BaseProcess] = []
        for share in self.shares:
            mine, theirs = context.Pipe()
            proc = context.Process(target=_work, args=(theirs, cfg, limit, drop_rate, drop_seed, share, own_vehicles),
                                   daemon=True)
            proc.start()
            theirs.close()     # the worker's end is the worker's alone: its exit then ends the pipe here
            self.conns.append(mine)
            self.procs.append(proc)
        # the plans each process's agents hear from the others': only those cross
        self.hears: list[list[int]] = []
        for conn, worker in zip(self.conns, self.procs, strict=True):
            hears = self._take(conn, worker)
            assert isinstance(hears, list)
            self.hears.append(hears)
        # a worker whose agents hear only this process's can be sent tick k + 1 as soon as this process
        # has flown tick k, while it still solves its own tick k (with 2 processes: every worker)
        self.early = [own_vehicles and set(h) <= set(self.here.agents) for h in self.hears]
        self._sent: list[int] = [-1] * len(self.conns)    # the newest tick sent to each worker
        self._last: dict[int, Heard] = {}       # the last tick's plans of every process's agents
        self.truth: dict[int, np.ndarray] = {}  # the workers' vehicles' true states of the tick collected

    def _take(self, conn: Connection, proc: BaseProcess) -> object:
        try:
            while not conn.poll(_LOOK):
                if not proc.is_alive():
                    raise EOFError
            got = conn.recv()
        except (EOFError, OSError):
            raise _ended(proc) from None
        if isinstance(got, Exception):
            raise got
        return got

    def _send(self, conn: Connection, proc: BaseProcess, message: object) -> None:
        try:
            conn.send(message)
        except OSError:         # its end gone: BrokenPipeError, ConnectionResetError
            raise _ended(proc) from None

    def _job_for(self, w: int, job: TickJob, plans: Mapping[int, Heard]) -> TickJob:
        """Worker w's part of ``job``, with the ``plans`` of tick k-1 its agents hear."""
        odometry = {} if self.own_vehicles else {i: x for i, x in job.odometry.items() if self.owner.get(i) == w}
        return replace(job, odometry=odometry, heard=_heard(plans, self.hears[w]))

    def send(self, job: TickJob) -> None:
        """Tick k's job: the workers not sent it yet start on their shares now; this process's is flown by ``collect``.

        With ``own_vehicles`` the job's ``odometry`` is this process's agents' alone, and ``flying`` the run's.
        """
        for w, (conn, proc) in enumerate(zip(self.conns, self.procs, strict=True)):
            if self._sent[w] < job.tick:
                self._send(conn, proc, self._job_for(w, job, self._last))
                self._sent[w] = job.tick
        self.here.send(replace(job, odometry={i: x for i, x in job.odometry.items() if i in self.here.agents},
                               heard=_heard(self._last, self.here.hears)))
        self._order = list(job.flying)

    def collect(self, ahead: TickJob | None = None) -> dict[int, Plan]:
        """The plans of the job sent, in its order, as one process answers.

        ``ahead``: the next tick's job (no odometry), sent to the ``early`` workers as soon as this
        process's agents have flown, so that they do not wait for the rest of this tick.
        """
        plans = self.here.collect()
        if ahead is not None:
            mine = {i: Heard.of(p) for i, p in plans.items()}
            for w, (conn, proc) in enumerate(zip(self.conns, self.procs, strict=True)):
                if self.early[w]:
                    self._send(conn, proc, self._job_for(w, ahead, mine))
                    self._sent[w] = ahead.tick
        self.truth = {}
        for conn, proc in zip(self.conns, self.procs, strict=True):
            got = self._take(conn, proc)
            assert isinstance(got, tuple)
            theirs, truth = got
            plans.update(theirs)
            self.truth.update(truth)
        self._last = {i: Heard.of(p) for i, p in plans.items()}
        return {i: plans[i] for i in self._order}

    def finish(self, tick: int) -> dict[int, Links]:
        """After the last tick: every agent's links (its plans received first, as after any other tick)."""
        for conn, proc, hears in zip(self.conns, self.procs, self.hears, strict=True):
            assert isinstance(hears, list)
            self._send(conn, proc, (tick, _heard(self._last, hears)))
        links = self.here.finish(tick, _heard(self._last, self.here.hears))
        for conn, proc in zip(self.conns, self.procs, strict=True):
            got = self._take(conn, proc)
            assert isinstance(got, dict)
            links.update(got)
        return links

    def close(self) -> None:
        for conn, proc in zip(self.conns, self.procs, strict=True):
            try:
                conn.send(None)
            except (BrokenPipeError, OSError):
                pass
            proc.join(timeout=10)
            if proc.is_alive():
                proc.kill()
                proc.join(timeout=10)
