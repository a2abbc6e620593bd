"""When an agent solves which tick: its tick rules as a state machine, with the clock given.

``TickClock`` is tick k <-> its time (the run's epoch + k dt, as the leader stamps it), for every
place a tick meets a time. ``AgentTicks`` holds what an agent waits on (the leader's plans by tick,
the deadline, the wait for the world's odometry) and answers ``steps``: what to do now.

- ``Solve(k, give_up)``: tick k has what it needs (the leader's x_r(.|k), every neighbour's tick
  k-1 plan, the vehicle's x_i(k), the live commands the leader issued up to k),
  or it waited long enough (``give_up``: in real time the
  deadline passed, at --rate max the world's odometry is overdue) and goes with what it has.
- ``Coast(to, why)``: ticks next..to-1 are past for the swarm (the leader or the world is ahead,
  or real time is ``run.catch_up`` ticks ahead of the agent): fly them on the previous plan.
- ``Wait(deadline)``: in real time, the deadline to arm (seconds on the run's clock, as the
  leader plans' arrivals), the first time a tick waits; the steps end there, or with nothing at
  all until the next event.

It knows no ROS: the node passes each event in (``leader_plan``, ``solved``, ``coasted_to``) and
walks ``steps`` with the clocks and a ``TickView`` of what it holds (neighbour plans, odometry, the
world's tick); tests drive it with a fake view and a clock of numbers (test_ticks.py).
"""
from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Protocol

import numpy as np


@dataclass(frozen=True)
class TickClock:
    """Tick k's time, epoch + k dt, in ns; the leader stamps tick k so and every node reads it back so."""

    dt: float
    epoch_ns: int = 0

    @classmethod
    def from_stamp(cls, dt: float, tick: int, stamp_ns: int) -> TickClock:
        """The clock of a run whose tick ``tick`` is stamped ``stamp_ns``."""
        return cls(dt, int(stamp_ns) - round(tick * dt * 1e9))

    @property
    def period_ns(self) -> int:
        return round(self.dt * 1e9)

    def stamp_ns(self, tick: int) -> int:
        return self.epoch_ns + round(tick * self.dt * 1e9)

    def offset(self, t_ns: int) -> float:
        """Ticks since the epoch at ``t_ns`` (fractional): a stamp of tick k gives k."""
        return (t_ns - self.epoch_ns) / (self.dt * 1e9)

    def tick_of(self, t_ns: int) -> int | None:
        """The tick stamped ``t_ns`` (within 1e-6 tick), None if it is no tick's stamp."""
        k = round(self.offset(t_ns))
        return k if abs(self.offset(t_ns) - k) <= 1e-6 else None

    def ticks_behind(self, now_ns: int, tick: int) -> int:
        """Whole ticks the clock at ``now_ns`` is past ``tick``'s start (negative: ahead of it)."""
        return (now_ns - self.epoch_ns) // self.period_ns - tick


@dataclass(frozen=True)
class Solve:
    tick: int
    give_up: bool      # go with what has come: extrapolate missing plans (eq. 8), estimate the state


@dataclass(frozen=True)
class Coast:
    to: int            # fly next_tick..to-1 on the previous plan; to is solved next
    why: str


@dataclass(frozen=True)
class Wait:
    deadline: float | None = None   # real time: arm a timer for this moment (once per tick)


Step = Solve | Coast | Wait


@dataclass(frozen=True)
class LeaderPlan:
    """The leader's plan of a tick as an agent holds it: x_r(.|k), when it came, its stamp."""

    states: np.ndarray
    arrived: float      # s on the run's clock (the node's: ROS time with use_sim_time)
    stamp_ns: int
    commands: int = 0   # the live commands issued for ticks up to this one: the tick waits for them


class TickView(Protocol):
    """What the agent holds besides the tick rules' own state."""

    def take_back(self, tick: int) -> None:
        """Re-plan with the neighbours that rejoined and whose plans serve ``tick``."""

    def missing_plans(self, tick: int) -> list[int]:
        """The neighbours whose tick-1 plan has not come."""

    def has_odometry(self, tick: int) -> bool:
        """Whether the vehicle's report of ``tick`` itself has come."""

    def world_tick(self) -> int:
        """The newest tick the lockstep world has flown this vehicle to (-1: none, or no world)."""

    def commands_heard(self) -> int:
        """How many of the leader's live commands (/swarm/commands) have come."""


class AgentTicks:
    """One agent's tick rules (the module docstring); ``next_tick`` is the tick it solves next."""

    def __init__(self, dt: float, ticks: int, rate: str, lockstep: bool, deadline: float, catch_up: int,
                 odometry_patience: float, next_tick: int = 0) -> None:
        """``lockstep``: the built-in world flies the vehicle (its odometry of tick k is waited for).

        ``deadline`` (a fraction of dt) and ``catch_up`` (ticks) are run.deadline and run.catch_up;
        ``odometry_patience`` (s) is how long --rate max waits for the world's odometry (core.liveness).
        """
        self.dt, self.ticks, self.rate, self.lockstep = dt, ticks, rate, lockstep
        self.deadline, self.catch_up, self.odometry_patience = deadline, catch_up, odometry_patience
        self.next_tick = next_tick
        self.leader: dict[int, LeaderPlan] = {}
        self.coasted: set[int] = set()          # ticks flown on the previous plan, unsolved
        self.armed: float | None = None         # the deadline armed for next_tick
        self.waiting_since: float | None = None  # --rate max: since when next_tick waits for the world's odometry
        self.clock: TickClock | None = None      # the run's, from the leader's first stamp

    def leader_plan(self, tick: int, plan: LeaderPlan) -> None:
        if self.clock is None:
            self.clock = TickClock.from_stamp(self.dt, tick, plan.stamp_ns)
        self.leader[tick] = plan

    def steps(self, now: Callable[[], float], now_ns: Callable[[], int], deadline_passed: bool,
              view: TickView) -> Iterator[Step]:
        """What to do now, step by step: the caller does each step (and reports it) before asking the next.

        ``now_ns`` is the run's time (ns: the stamps', the arrivals' and the deadline's clock); ``now`` is
        the monotonic clock (s) that times the wait for the world's odometry, as core.liveness times
        silence: it measures a process, not the run. Ends after a ``Wait``, or when there is nothing
        to do until an event.
        """
        while self.leader:
            if self.next_tick not in self.leader:
                first = min(self.leader)
                if first < self.next_tick:
                    return
                # the leader is past tick k: this agent was respawned, or the leader itself skipped
                yield Coast(first, f'the leader is at tick {first}')
                deadline_passed = False
            newest = max(self.leader)
            if newest - self.next_tick >= self.catch_up:
                # the leader flew on without this agent (lost, respawned): its old ticks are past for everyone;
                # solving them one by one would keep it behind (and its vehicle off its commands) for as many ticks
                yield Coast(newest, f'the leader is already at tick {newest}')
                deadline_passed = False
            world = view.world_tick()
            if world > self.next_tick:
                # the world flew the vehicle past tick k without this agent (it was lost, or respawned)
                yield Coast(min(world, self.ticks), f'the world has flown its vehicle to tick {world}')
                deadline_passed = False
                if self.next_tick not in self.leader:
                    return
            if self.rate == 'realtime':
                clock = self.clock
                assert clock is not None
                behind = clock.ticks_behind(now_ns(), self.next_tick)
                if behind >= self.catch_up:
                    yield Coast(min(self.next_tick + behind, self.ticks), f'{behind} ticks behind the clock')
                    deadline_passed = False     # that deadline was an old tick's
                    if self.next_tick not in self.leader:
                        return
            k = self.next_tick
            view.take_back(k)
            missing = view.missing_plans(k)
            if self.leader[k].commands > view.commands_heard():
                missing = [*missing, 0]       # a command for this tick is on its way (reliable, latched)
            has_state = view.has_odometry(k)
            give_up = deadline_passed or self._odometry_overdue(has_state, now())
            if (missing or (self.lockstep and not has_state and not give_up)) and not deadline_passed:
                if self.rate == 'realtime' and self.armed is None:
                    self.armed = self.leader[k].arrived + self.deadline * self.dt
                    yield Wait(self.armed)
                return
            yield Solve(k, give_up)
            deadline_passed = False

    def _odometry_overdue(self, has_state: bool, now: float) -> bool:
        """--rate max: the world's odometry of next_tick has been waited for ``odometry_patience``."""
        if self.rate != 'max' or has_state:
            self.waiting_since = None
            return False
        if self.waiting_since is None:
            self.waiting_since = now
        return now - self.waiting_since > self.odometry_patience

    def coasted_to(self, to: int) -> None:
        """Ticks next_tick..to-1 were flown on the previous plan; ``to`` is solved next."""
        for t in range(self.next_tick, to):
            self.coasted.add(t)
            self.leader.pop(t, None)
        self.next_tick = to
        self.armed = None

    def solved(self, tick: int) -> LeaderPlan:
        """Tick ``tick`` was solved (with the leader plan returned); the next one is waited for."""
        self.waiting_since = None
        self.armed = None
        self.next_tick = tick + 1
        return self.leader.pop(tick)
