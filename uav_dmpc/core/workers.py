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
from .errors import RunFailed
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
        self._job: tuple[int, np.ndarray, Mapping[int, AgentTick]] | None = None

    def send(self, tick: int, leader_states: np.ndarray, given: Mapping[int, AgentTick]) -> None:
        """Tick k's job: flown by ``collect``, here (in a worker process, the workers start on theirs now)."""
        self._job = (tick, leader_states, given)

    def collect(self) -> dict[int, Plan]:
        """The plans of the job sent, in its order."""
        assert self._job is not None, 'collect() before send()'
        tick, leader_states, given = self._job
        self._job = None
        return {i: fly(self.agents[i], tick, leader_states, g) for i, g in given.items()}

    def close(self) -> None:
        """Nothing to stop."""


def _work(conn: Connection, cfg: SwarmConfig, ids: Sequence[int]) -> None:
    """A worker: its agents, then one (tick, leader states, {i: AgentTick}) -> {i: Plan} per message."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)    # Ctrl-C is the simulator's: it stops its workers itself
    crew = LocalAgents(cfg, ids)
    conn.send('ready')
    while True:
        job = conn.recv()
        if job is None:
            return
        tick, leader_states, given = job
        try:
            crew.send(tick, leader_states, given)
            conn.send(crew.collect())
        except Exception as exc:   # noqa: BLE001 - the simulator raises it, with what it was
            conn.send(RuntimeError(f'worker of UAVs {list(ids)}, tick {tick}: {type(exc).__name__}: {exc}'))


_LOOK = 1.0        # s between looks at a worker that has not answered yet: is it still alive?


def _ended(proc: BaseProcess) -> RunFailed:
    proc.join(timeout=_LOOK)
    return RunFailed(f'a simulator worker process ended unexpectedly (exit code {proc.exitcode})')


class WorkerAgents:
    """The agents spread over ``jobs`` processes, UAV i to process i mod jobs.

    This process is one of them (it solves its share while the jobs - 1 workers solve theirs, and
    the simulator scores the tick before while they do: Simulator._fly).
    """

    def __init__(self, cfg: SwarmConfig, jobs: int) -> None:
        context = mp.get_context('spawn')     # a clean interpreter: no solver or lock of this one inherited
        ids = list(cfg.ids)
        shares = [ids[w::jobs] for w in range(min(jobs, len(ids)))]
        self.here = LocalAgents(cfg, shares[0])
        self.shares = shares[1:]
        self.owner = {i: w for w, share in enumerate(self.shares) for i in share}
        self.conns: list[Connection] = []
        self.procs: list[BaseProcess] = []
        for share in self.shares:
            mine, theirs = context.Pipe()
            proc = context.Process(target=_work, args=(theirs, cfg, share), daemon=True)
            proc.start()
            theirs.close()     # the worker's end is the worker's alone: its exit then ends the pipe here
            self.conns.append(mine)
            self.procs.append(proc)
        for conn, worker in zip(self.conns, self.procs, strict=True):
            self._take(conn, worker)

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

    def send(self, tick: int, leader_states: np.ndarray, given: Mapping[int, AgentTick]) -> None:
        """Tick k's job: the workers start on their shares now; this process's share is flown by ``collect``."""
        parts: list[dict[int, AgentTick]] = [{} for _ in self.shares]
        for i, g in given.items():
            if i in self.owner:
                parts[self.owner[i]][i] = g
        for conn, proc, part in zip(self.conns, self.procs, parts, strict=True):
            try:
                conn.send((tick, leader_states, part))
            except OSError:         # its end gone: BrokenPipeError, ConnectionResetError
                raise _ended(proc) from None
        self.here.send(tick, leader_states, {i: g for i, g in given.items() if i in self.here.agents})
        self._order = list(given)

    def collect(self) -> dict[int, Plan]:
        """The plans of the job sent, in its order, as one process answers."""
        plans = self.here.collect()
        for conn, proc in zip(self.conns, self.procs, strict=True):
            got = self._take(conn, proc)
            assert isinstance(got, dict)
            plans.update(got)
        return {i: plans[i] for i in self._order}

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
