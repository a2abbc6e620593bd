"""The tracking agents of a simulation, solved in this process or spread over worker processes (sim --jobs N).

Algorithm 1 solves every agent's tick k from the leader's tick-k prediction and the neighbours'
tick k-1 plans, so the agents of a tick are independent: each worker holds its share of the
agents (their solvers, states, previous plans, estimators) and flies them tick by tick from what
the simulator sends it. A worker runs the very calls the in-process agents run (``fly``), so a run
with N workers is the run with one, to 0 m.
"""
from __future__ import annotations

import multiprocessing as mp
import signal
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from multiprocessing.connection import Connection
from multiprocessing.process import BaseProcess

import numpy as np

from .agent import TrackingAgent
from .config import SwarmConfig
from .controller import SolverShare
from .plan import Plan
from .scheme import LeaderEstimate


@dataclass(frozen=True)
class AgentTick:
    """What agent i flies tick k from: its vehicle's odometry, its neighbours now, their x^_j(.|k), the relay's."""

    odometry: np.ndarray
    neighbours: tuple[int, ...]          # of the graph's N_i, those not lost
    assumed: Mapping[int, np.ndarray]    # j -> x^_j(0..Np|k), eq. (8)
    heard: Sequence[LeaderEstimate]      # the leader estimates of the neighbours' plans (relay scheme)


def fly(agent: TrackingAgent, tick: int, leader_states: np.ndarray, given: AgentTick) -> Plan:
    """Agent i's tick k: take x_i(k) from odometry, solve (13)-(14), and apply u*(0|k) to its own state."""
    agent.observe(given.odometry)
    agent.fly_with(given.neighbours)
    plan = agent.plan(tick, leader_states, given.assumed, heard=given.heard)
    agent.advance()     # its own x*(1|k): the vehicles' step does not enter it
    return plan


class LocalAgents:
    """The agents in this process: every one (jobs = 1), or this process's share."""

    def __init__(self, cfg: SwarmConfig, ids: Sequence[int] | None = None) -> None:
        share = SolverShare()     # this run's agents here build each shape of local problem once
        self.agents = {i: TrackingAgent(cfg, i, share=share) for i in (cfg.ids if ids is None else ids)}

    def fly(self, tick: int, leader_states: np.ndarray, given: Mapping[int, AgentTick]) -> dict[int, Plan]:
        return {i: fly(self.agents[i], tick, leader_states, g) for i, g in given.items()}

    def close(self) -> None:
        """Nothing to stop."""


def _work(conn: Connection, cfg: SwarmConfig, ids: Sequence[int]) -> None:
    """A worker: its agents, then one (tick, leader states, {i: AgentTick}) -> {i: Plan} per message."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)    # Ctrl-C is the simulator's: it stops its workers itself
    agents = LocalAgents(cfg, ids).agents
    conn.send('ready')
    while True:
        job = conn.recv()
        if job is None:
            return
        tick, leader_states, given = job
        try:
            conn.send({i: fly(agents[i], tick, leader_states, g) for i, g in given.items()})
        except Exception as exc:   # noqa: BLE001 - the simulator raises it, with what it was
            conn.send(RuntimeError(f'worker of UAVs {list(ids)}, tick {tick}: {type(exc).__name__}: {exc}'))


HERE_SHARE = 0.8   # of an even share of the agents, solved by the simulator's process (bench/sim_jobs.py)


class WorkerAgents:
    """The agents spread over ``jobs`` processes: this one (a smaller share) and jobs - 1 workers.

    This process solves its share while the workers solve theirs.
    """

    def __init__(self, cfg: SwarmConfig, jobs: int) -> None:
        context = mp.get_context('spawn')     # a clean interpreter: no solver or lock of this one inherited
        ids = list(cfg.ids)
        jobs = min(jobs, len(ids))
        # this process also does the simulator's own work of each tick (eq. 8, the metrics, the vehicles):
        # it solves a smaller share, so that it and the workers finish their ticks together
        here = max(1, round(len(ids) * HERE_SHARE / jobs))
        rest = ids[here:]
        self.here = LocalAgents(cfg, ids[:here])
        self.shares = [share for share in (rest[w::jobs - 1] for w in range(jobs - 1)) if share]
        self.owner = {i: w for w, share in enumerate(self.shares) for i in share}
        self.conns: list[Connection] = []
        self.procs: list[BaseProcess] = []
        for share in self.shares:
            mine, theirs = context.Pipe()
            proc = context.Process(target=_work, args=(theirs, cfg, share), daemon=True)
            proc.start()
            self.conns.append(mine)
            self.procs.append(proc)
        for conn in self.conns:
            self._take(conn)

    def _take(self, conn: Connection) -> object:
        try:
            got = conn.recv()
        except EOFError:
            raise RuntimeError('a simulator worker process ended unexpectedly') from None
        if isinstance(got, Exception):
            raise got
        return got

    def fly(self, tick: int, leader_states: np.ndarray, given: Mapping[int, AgentTick]) -> dict[int, Plan]:
        parts: list[dict[int, AgentTick]] = [{} for _ in self.shares]
        for i, g in given.items():
            if i in self.owner:
                parts[self.owner[i]][i] = g
        for conn, part in zip(self.conns, parts, strict=True):
            conn.send((tick, leader_states, part))
        plans = self.here.fly(tick, leader_states, {i: g for i, g in given.items() if i in self.here.agents})
        for conn in self.conns:
            got = self._take(conn)
            assert isinstance(got, dict)
            plans.update(got)
        return {i: plans[i] for i in given}      # in the order the simulator asked, as one process answers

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
