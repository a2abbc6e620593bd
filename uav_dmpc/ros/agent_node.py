"""Tracking UAV i as its own process.

Every tick it takes the leader's tick-k prediction and its neighbours' tick k-1 plans,
solves its local MPC with the core, applies u*(0|k) and publishes its horizon on /uav{i}/predicted_trajectory.

It never mixes ticks: tick k waits for the plans of tick k-1. In real time a plan still
missing ``run.deadline`` * dt after the leader's tick-k message is replaced by the last
one received extrapolated with eq. (8), and flagged in the published message. An agent
``run.catch_up`` ticks behind the clock (it froze, or solves slower than dt) flies the ticks
it missed on its previous plan, publishes them as such, and solves the current tick.
"""
from __future__ import annotations

import functools
import random
import time
from typing import Any

import numpy as np

from ..core.agent import TrackingAgent
from ..core.controller import BUDGET_STATUS, SolverShare
from ..core.errors import ConfigError
from ..core.liveness import Liveness, silence_limit
from ..core.mission import Command
from ..core.neighbours import NeighbourBook
from ..core.plan import OK, Plan
from ..core.ticks import AgentTicks, Coast, LeaderPlan, Solve, TickClock
from . import interface
from .conversions import command_to_cdr, msg_to_plan, plan_to_cdr, stamp_ns, time_of
from .swarm_node import RunCounts, SwarmNode, run_node

# a process flies one run on one executor thread: its agents (a group's) build each shape of problem once
_SHARE = SolverShare()
RESPAWN_MATCHING = 5.0   # s a respawned agent waits for its peers to match it (~0.2 s here; more on a loaded host)


class AgentNode(SwarmNode):
    FLIES_A_VEHICLE = True

    def __init__(self, name: str = 'agent') -> None:
        super().__init__(name, 1)
        self._declare('debug_solve_delay', 0.0, 'testing: extra seconds spent in every solve')
        self._declare('debug_crash_tick', -1, 'testing: exit with an error at this tick (-1: never)')
        self._declare('debug_hang_on_exit', False, 'testing: hang after the last tick, as a DDS shutdown deadlock does')
        self._declare('debug_drop_rate', 0.0, 'testing: the fraction of neighbour plans this UAV loses, at random')
        self._declare('debug_drop_seed', 0, 'testing: the seed of those losses (with the UAV id)')
        self._declare('resume_tick', -1, "respawned: the tick of this UAV's last published plan (-1: start at 0)")
        self._declare('resume_plan', [0.0], "respawned: that plan's states x(0..Np), then its inputs, flattened")
        cfg = self.cfg
        if self.uav_id not in cfg.ids:
            raise ConfigError(cfg.source, 'uav_id', f'{self.uav_id} is not a tracking UAV of this configuration')
        self.agent = TrackingAgent(cfg, self.uav_id, share=_SHARE)
        nbrs = self.agent.neighbour_ids
        u = cfg.uav(self.uav_id)
        self.declare_facts({   # what this UAV flies, derived from the swarm parameters
            'neighbours': ([int(j) for j in nbrs] or [0], 'N_i ([0] = none)'),
            'leader_link': (bool(cfg.graph.b(self.uav_id)), 'b_i'),
            'offset': (u.offset.tolist(), 'p_ir (m)'),
        })
        self.delay = float(self.get_parameter('debug_solve_delay').value)
        self.crash_tick = int(self.get_parameter('debug_crash_tick').value)
        self.book = NeighbourBook({j: cfg.uav(j).initial_state for j in nbrs}, cfg.dt, cfg.horizon)
        self.pub = self.publisher(interface.trajectory(self.uav_id))
        self.cmd_pub = self.publisher(interface.command(self.uav_id))
        if self.vehicles == 'world':
            self.expect(self.cmd_pub, interface.command(self.uav_id))
        self.expect(self.subscribe_odometry(interface.odometry(self.uav_id), self.on_odometry),
                    interface.odometry(self.uav_id))
        self.stale_count = 0
        self.expect(self.pub, interface.trajectory(self.uav_id))
        self.expect(self.subscribe_plans(0, self.on_leader), interface.trajectory(0))
        for j in nbrs:
            topic = interface.trajectory(j)
            self.expect(self.subscribe_plans(j, functools.partial(self.on_neighbour, j)), topic)
        self.neighbours = Liveness(nbrs, silence_limit(cfg, self.rate))
        # the tick rules (core.ticks): the leader's plans by tick, the deadline, the wait for odometry
        self.ticks = AgentTicks(cfg.dt, cfg.ticks, self.rate, self.vehicles == 'world', cfg.deadline, cfg.catch_up,
                                self.neighbours.timeout)
        self.late_count = 0
        self.deadline_timer: Any = None
        self.retry_timer: Any = None            # respawned: try again while the peers match it
        self.rejoining: set[int] = set()   # back, but ahead of this UAV: flown with from the tick after its plan
        self.drop_rate = float(self.get_parameter('debug_drop_rate').value)
        if not 0.0 <= self.drop_rate < 1.0:
            raise ConfigError('parameter debug_drop_rate', 'debug_drop_rate',
                              f'must be in [0, 1), got {self.drop_rate}')
        seed = int(self.get_parameter('debug_drop_seed').value) * 1000 + self.uav_id
        self.drop_rng = random.Random(seed) if self.drop_rate else None
        self.injected_drops = 0
        self.leader_window: tuple[int, int] | None = None   # while respawned and waiting for the leader
        self.matching_until: float | None = None            # respawned: hold its plans until its peers match
        resume_tick = int(self.get_parameter('resume_tick').value)
        if resume_tick >= 0:
            self.resume(resume_tick, list(self.get_parameter('resume_plan').value))
        self.follow_commands(self.on_command)
        self.watch_exits(self.neighbours, self.watch_neighbours)
        self.create_timer(0.1, self.watch_neighbours)
        self.start_heartbeat()

    def resume(self, tick: int, values: list[float]) -> None:
        """A respawned agent: go on from its last published plan, knowing nothing of its neighbours yet."""
        n = self.cfg.horizon
        data = np.array(values, dtype=float)
        if tick > self.cfg.ticks or data.size != (n + 1) * 6 + n * 3 or not np.isfinite(data).all():
            raise ConfigError('parameter resume_plan', 'resume_plan', f'must be {(n + 1) * 6 + n * 3} finite numbers '
                              f'(x(0..{n}) then u(0..{n - 1})) of a tick in 0..{self.cfg.ticks}')
        plan = Plan(self.uav_id, tick, data[:(n + 1) * 6].reshape(n + 1, 6), data[(n + 1) * 6:].reshape(n, 3))
        self.agent.resume(plan)
        self.ticks.next_tick = self.last_tick = tick + 1
        nbrs = self.agent.neighbour_ids
        self.agent.fly_with(())
        for j in nbrs:
            self.book.forget(j)         # their plans come again: they are taken back as neighbours that rejoin
        self.neighbours.unknown(nbrs, tick + 1)
        self.leader_window = (tick + 1, self.cfg.ticks)   # the leader may be far on: take its first plan, any tick
        # its topics are new to the others: what it publishes before they match them is lost (volatile)
        self.matching_until = time.monotonic() + RESPAWN_MATCHING
        self.log.warning(f'respawned: going on from its plan of tick {tick}, at x*(1|{tick})')

    def on_exit(self) -> None:
        if self.finished and self.get_parameter('debug_hang_on_exit').value:
            self.log.warning('debug_hang_on_exit: hanging after the last tick as asked')
            time.sleep(3600)

    @property
    def next_tick(self) -> int:
        return self.ticks.next_tick

    def on_leader(self, msg: Any) -> None:
        coasted = msg.tick in self.ticks.coasted
        taken = msg.tick in self.ticks.leader or (msg.tick < self.next_tick and not coasted)
        window = self.leader_window or self.ticks_around(self.next_tick)
        if not self.plan_ok(msg, 0, window, duplicate=taken) or coasted:
            return
        self.leader_window = None
        self.ticks.leader_plan(int(msg.tick), LeaderPlan(msg_to_plan(msg).states, self.now_ns() / 1e9,
                                                         stamp_ns(msg.header.stamp), int(msg.command_count)))
        self.try_solve()

    def on_odometry(self, msg: Any) -> None:
        if self.take_odometry(self.uav_id, msg):
            self.try_solve()

    def on_command(self, command: Command, _detail: str) -> None:
        """A live formation or obstacle set, flown from its tick (a tick already flown: the next one)."""
        self.agent.scene.command(command)
        self.try_solve()

    def own_state(self, k: int, give_up: bool) -> tuple[Any, str] | None:
        """x_i(k) and where it came from ('odometry' | 'estimated' | 'stale'); None: wait for it.

        A lockstep world's odometry of tick k is waited for (until ``give_up``); an external
        vehicle's nearest report is flown to the tick's time (core.odometry); with neither,
        the agent's own prediction x*(1|k-1) is flown and flagged stale.
        """
        t = self.clock().stamp_ns(k)
        exact = self.odometry.exact(t)
        if exact is not None:
            return exact, 'odometry'
        if self.vehicles == 'world' and not give_up:
            return None
        plain = not self.cfg.model.lag and not self.cfg.estimation.disturbance    # eq. (1): the paper's model
        guess = self.odometry.estimate(t, self.agent.previous.applied_input if self.agent.previous else [0, 0, 0],
                                       None if plain else self.agent.fly)
        if guess is not None:
            return guess[0], 'estimated'
        return self.agent.state, 'stale'

    def on_neighbour(self, j: int, msg: Any) -> None:
        if self.drop_rng is not None and self.drop_rng.random() < self.drop_rate:
            self.injected_drops += 1      # --drop-rate: this link lost the plan
            return
        lost = j in self.neighbours.lost
        if not self.plan_ok(msg, j, self.ticks_around(self.next_tick),
                            duplicate=not lost and self.book.has(j, int(msg.tick))):
            return
        self.neighbours.heard(j)
        if lost:
            self.neighbours.rejoin(j, int(msg.tick))
            plan = msg_to_plan(msg)
            self.book.follow(j, plan.tick, plan.states, plan.leader_estimate)
            self.rejoining.add(j)
            self.log.warning(f'tick {self.next_tick}: neighbour uav{j} is back (tick {msg.tick}): '
                             f'flown with again from tick {max(self.next_tick, int(msg.tick) + 1)}')
        else:
            plan = msg_to_plan(msg)
            self.book.receive(j, plan.tick, plan.states, plan.leader_estimate)
        self.try_solve()

    def take_back(self, k: int) -> None:
        """Re-plan with the rejoined neighbours whose plans can serve tick k."""
        for j in sorted(self.rejoining):
            if self.book.serves(j, k):
                self.rejoining.discard(j)
                self.agent.add_neighbour(j)
                self.log.warning(f'tick {k}: re-planning with {list(self.agent.neighbour_ids)}')

    def missing_plans(self, k: int) -> list[int]:
        """The neighbours whose tick k-1 plan, needed to solve tick k, has not arrived."""
        return [j for j in self.agent.neighbour_ids if not self.book.has(j, k - 1)]

    def watch_neighbours(self) -> None:
        """Drop the neighbours silent for the silence limit (core.liveness) or dead; re-plan without them."""
        k = self.next_tick
        silent = self.neighbours.newly_lost(time.monotonic(), self.missing_plans(k), k - 1)
        for j in silent:
            self.agent.drop_neighbour(j)
            self.book.forget(j)
            self.log.warning(f'tick {self.next_tick}: neighbour uav{j} {self.neighbours.why(j)}: lost, '
                             f're-planning with {list(self.agent.neighbour_ids)}')
        if silent or self.ticks.waiting_since is not None:
            self.try_solve()

    def try_solve(self, deadline_passed: bool = False) -> None:
        """Do what the tick rules say now (core.ticks): coast, solve, or arm the deadline and wait."""
        if self.matching_until is not None:
            if not self.matched() and time.monotonic() < self.matching_until:
                if self.retry_timer is None:
                    self.retry_timer = self.create_timer(0.02, self.retry_once)
                return
            self.matching_until = None
        # the node's clock (use_sim_time: /clock) for the ticks' times and the deadline's timer alike
        for step in self.ticks.steps(time.monotonic, self.now_ns, deadline_passed, self):
            if self.finished:
                return
            if isinstance(step, Coast):
                self.coast_to(step.to, step.why)
            elif isinstance(step, Solve):
                state = self.own_state(step.tick, step.give_up)
                assert state is not None     # the rules solve a lockstep tick without odometry only on giving up
                self.solve(step.tick, *state)
            elif step.deadline is not None and self.deadline_timer is None:
                self.deadline_timer = self.create_timer(max(0.0, step.deadline - self.now_ns() / 1e9),
                                                        self.on_deadline)

    # the TickView of core.ticks
    def commands_heard(self) -> int:
        return self.commands_heard_count

    def has_odometry(self, tick: int) -> bool:
        return self.odometry.exact(self.clock().stamp_ns(tick)) is not None

    def retry_once(self) -> None:
        if self.retry_timer is not None:     # one-shot
            self.destroy_timer(self.retry_timer)
            self.retry_timer = None
        self.try_solve()

    def world_tick(self) -> int:
        """The newest tick the built-in world has reported this vehicle at (-1 if none or not the world)."""
        if self.vehicles != 'world' or not self.odometry or not self.ticks.leader:
            return -1
        clock = self.clock()
        return self.odometry.newest_tick(clock.epoch_ns, clock.period_ns)

    def clock(self) -> TickClock:
        """The run's tick clock, from the leader's stamps (tick k at epoch + k dt)."""
        clock = self.ticks.clock
        assert clock is not None, 'no leader plan yet'
        return clock

    def coast_to(self, current: int, why: str) -> None:
        """Fly ticks next_tick..current-1 on the previous plan and publish them as such; solve current next."""
        k = self.next_tick
        if self.deadline_timer is not None:
            self.destroy_timer(self.deadline_timer)
            self.deadline_timer = None
        epoch_ns = self.clock().epoch_ns
        for t in range(k, current):
            self.pub.publish(plan_to_cdr(self.agent.coast(t), self.cfg.dt, epoch_ns, self.run_id))
            self.agent.advance()
        self.ticks.coasted_to(current)
        self.book.forget_before(current)
        self.last_tick = current - 1
        # behind at the last tick there is nothing left to fly before it
        flown = 'no tick' if current <= k else f'tick {k}' if current == k + 1 else f'ticks {k}..{current - 1}'
        self.log.warning(f'tick {k}: {why}: flew {flown} on the previous plan, solving tick {current}')

    def on_deadline(self) -> None:
        self.destroy_timer(self.deadline_timer)
        self.deadline_timer = None
        self.try_solve(deadline_passed=True)

    def solve(self, k: int, state: Any, source: str) -> None:
        if self.deadline_timer is not None:
            self.destroy_timer(self.deadline_timer)
            self.deadline_timer = None
        if k == self.crash_tick:
            self.crash(3, f'debug_crash_tick: crashing at tick {k} as asked', [self.pub, self.cmd_pub])
            return
        self.running()
        assumed: dict[int, Any] = {}
        late: list[int] = []
        for j in self.agent.neighbour_ids:
            assumed[j], was_late = self.book.assumed(j, k)
            if was_late:
                late.append(j)
        if late:
            self.late_count += len(late)
            self.log.warning(f'tick {k}: plans of {late} late, extrapolated with eq. (8)')
        if source == 'stale':
            self.stale_count += 1
            self.log.warning(f'tick {k}: no odometry within {self.cfg.odometry_max_age:g} s of the tick: '
                             f'flying its own prediction x*(1|k-1) ({self.stale_count} stale so far)',
                             every=2.0)
        else:
            if source == 'estimated' and self.vehicles == 'world':
                # the lockstep world's odometry of this tick never came: an older report flown on is a fallback
                self.stale_count += 1
                # real time gives up at the tick's deadline, --rate max after the silence limit (core.ticks)
                waited = (f'by its deadline ({self.cfg.deadline:g} dt into the tick)' if self.rate == 'realtime'
                          else f'after {self.neighbours.timeout:g} s')
                self.log.warning(f'tick {k}: no odometry of this tick from the world {waited}: flying its '
                                 f'last report to the tick ({self.stale_count} stale so far)',
                                 every=2.0)
            self.agent.observe(state)
        if self.delay:
            time.sleep(self.delay)
        leader = self.ticks.solved(k)
        leader_states, stamp = leader.states, time_of(leader.stamp_ns)
        heard = [self.book.leader_estimate(j, k) for j in self.agent.neighbour_ids]   # relay scheme only
        # real time: every solve fits mpc.solver.time_budget; --rate max leaves the result to the numbers alone
        budget = self.cfg.solver.time_budget if self.rate == 'realtime' else None
        plan = self.agent.plan(k, leader_states, assumed, late, self.late_count, heard, budget)
        if plan.solver_status.startswith(BUDGET_STATUS):
            flown = 'its iterate' if plan.status == OK else 'the shifted previous plan'
            self.log.warning(f'tick {k}: {plan.solver_status}: flew {flown}', every=2.0)
        self.cmd_pub.publish(command_to_cdr(plan.applied_input, stamp))   # before the plan: the world needs it
        # the tick's time, as the leader stamped it; the bytes written directly (ros.cdr.trajectory_cdr)
        self.pub.publish(plan_to_cdr(plan, self.cfg.dt, run_id=self.run_id, stamp=stamp))
        self.agent.advance()
        self.book.forget_before(k)
        self.last_tick = k
        if k >= self.cfg.ticks:
            injected = f'{self.injected_drops} neighbour plans lost to --drop-rate' if self.drop_rng else ''
            n = len(self.ticks.coasted)
            coasted = f'{n} ticks flown on the previous plan, unsolved' if n else ''
            stale = f'{self.stale_count} ticks on stale odometry' if self.stale_count else ''
            self.finish('; '.join(filter(None, (f'{k + 1} ticks, {plan.fallback_count} fallbacks, {self.late_count} '
                                                f'late plans', coasted, stale, self.neighbours.summary(),
                                                injected))), [self.pub, self.cmd_pub],
                        RunCounts(fallbacks=plan.fallback_count, late_plans=self.late_count,
                                  stale_ticks=self.stale_count, coasted_ticks=n,
                                  injected_drops=self.injected_drops, lost=dict(self.neighbours.lost)))


def main(args: list[str] | None = None) -> int:
    return run_node(AgentNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
