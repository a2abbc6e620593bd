"""The vehicles of a run in one process: what Gazebo or the real fleet is to the swarm.

Each vehicle flies its latest acceleration command (/uav{i}/cmd_accel) under the
configuration's plant model (core.plant) and reports, once per tick and stamped with the
tick's time, its state on /uav{i}/odom (with the odometry noise) and /uav{i}/ground_truth
(exact). The world steps in lockstep with the leader's ticks: on the leader's tick-k plan it
flies every vehicle from tick k-1 to k on its command of tick k-1, then publishes. At
--rate max it waits for those commands (as the leader's barrier waits for the plans), so a
run equals the in-process simulator; in real time a command that has not come is held from
the tick before, as a vehicle holds its last setpoint. A vehicle whose agent died (bringup's
/swarm/exits), or is silent for the silence limit (core.liveness), flies on at zero acceleration.
The tracked UAV 0 flies the leader's reference: no disturbance, no noise.

With plant.model crazyflow the tracking UAVs are quadrotors (core.quadrotor) that fly from their
plan's x*(0|k) under the command, as a Crazyflie streams cmd_full_state: the world also takes
each agent's plan (/uav{i}/predicted_trajectory), at --rate max waits for it as for the command, and in real
time continues the last setpoint when a plan is late. Their odometry carries the attitude and
body rates; its twist is in the body frame (REP 105's child frame).
"""
from __future__ import annotations

import functools
import time
from typing import Any

import numpy as np

from ..core.barrier import TickBarrier
from ..core.config import PlantModel
from ..core.fleet import fleet
from ..core.liveness import Liveness, silence_limit
from ..core.plant import Vehicle
from ..core.ticks import TickClock
from . import interface
from .cdr import read_accel_stamped
from .conversions import msg_to_command, msg_to_plan, report_to_odometry_cdr, stamp_ns, state_to_odometry_cdr, time_of
from .swarm_node import RunCounts, SwarmNode, run_node
from .validation import DropKind, Problem


class WorldNode(SwarmNode):
    def __init__(self) -> None:
        super().__init__('world', 0)
        cfg = self.cfg
        # before anything is matched: crazyflow's build and JIT take seconds, and no tick may wait on them
        self.fleet = fleet(cfg.plant, {u.id: u.initial_state for u in cfg.uavs}, cfg.dt)
        self.reference = Vehicle(PlantModel(), 0, cfg.leader_initial_state, cfg.dt)   # UAV 0
        self.tracks_plans = cfg.plant.model == 'crazyflow'
        self.odom_pubs = {i: self.publisher(interface.odometry(i)) for i in (0, *cfg.ids)}
        self.truth_pubs = {i: self.publisher(interface.ground_truth(i)) for i in (0, *cfg.ids)}
        for i in cfg.ids:
            self.expect(self.odom_pubs[i], interface.odometry(i))
            self.expect(self.truth_pubs[i], interface.ground_truth(i))
            on_command = functools.partial(self.on_command, i)
            self.expect(self.subscribe_read(interface.command(i), read_accel_stamped, on_command), interface.command(i))
            if self.tracks_plans:
                self.expect(self.subscribe_plans(i, functools.partial(self.on_plan, i)), interface.trajectory(i))
        self.expect(self.subscribe_plans(0, self.on_leader), interface.trajectory(0))
        self.leader_inputs: dict[int, np.ndarray] = {}     # tick -> the reference's u(0|k) for UAV 0
        self.plans: dict[int, dict[int, np.ndarray]] = {}      # tick -> {uav: x*(0|k)} (crazyflow)
        self.late_plans = 0                                     # vehicle-ticks flown on without their plan
        self.held = {i: np.zeros(3) for i in cfg.ids}      # each vehicle's last command
        self.clock: TickClock | None = None                # the run's, from the leader's first plan
        self.stepped = -1                                   # the last tick published
        self.agents = Liveness(cfg.ids, silence_limit(cfg, self.rate))
        self.commands: TickBarrier[np.ndarray] = TickBarrier(self.agents)   # tick -> {uav: u*(0|k)}
        self.watch_exits(self.agents, self.advance)
        self.held_ticks = 0                                 # vehicle-ticks flown on a held command
        self.late_commands = 0                              # of those, commands that came after their tick
        self.create_timer(0.05, self.advance)
        self.start_heartbeat()

    def on_leader(self, msg: Any) -> None:
        # the leader's u(0|k) flies the reference from tick k to k + 1: taken until tick k + 1 is flown
        taken = int(msg.tick) in self.leader_inputs or int(msg.tick) < self.stepped
        if not self.plan_ok(msg, 0, self.ticks_around(self.stepped + 1), duplicate=taken):
            return
        k = int(msg.tick)
        if self.clock is None:
            self.clock = TickClock.from_stamp(self.cfg.dt, k, stamp_ns(msg.header.stamp))
        self.leader_inputs[k] = msg_to_plan(msg).inputs[0]
        self.advance()

    def on_command(self, uav_id: int, msg: Any) -> None:
        """A command counts for the tick its stamp names; one stamped at no tick of this run is dropped."""
        sender = self.topic_name(interface.command(uav_id).name)
        if self.clock is None:
            self.drop(sender, Problem(DropKind.TICK, 'a command before tick 0'))
            return
        k = self.clock.tick_of(stamp_ns(msg.header.stamp))
        if k is None or not self.stepped - 1 <= k <= self.cfg.ticks:
            offset = self.clock.offset(stamp_ns(msg.header.stamp))
            self.drop(sender, Problem(DropKind.STAMP,
                                      f'a command stamped at no current tick of this run ({offset:.3f} ticks)'))
            return
        self.agents.heard(uav_id)
        self.agents.rejoin(uav_id, k)  # a lost vehicle's agent is back: its next commands are waited for again
        if k < self.stepped:
            self.late_commands += 1    # its tick was flown on the command before (counted as held)
            return
        try:
            u = msg_to_command(msg)
        except ValueError as exc:
            self.drop(sender, Problem(DropKind.NOT_FINITE, str(exc)))
            return
        if not self.commands.add(k, uav_id, u):
            self.drop(sender, Problem(DropKind.DUPLICATE, 'duplicate of a command already taken'))
            return
        self.advance()

    def on_plan(self, uav_id: int, msg: Any) -> None:
        """A quadrotor's plan: its x*(0|k) starts the tick's setpoint."""
        k = int(msg.tick)
        if not self.plan_ok(msg, uav_id, self.ticks_around(self.stepped), duplicate=uav_id in self.plans.get(k, {})):
            return
        if k < self.stepped:
            return     # its tick was flown without it (counted as late)
        self.plans.setdefault(k, {})[uav_id] = msg_to_plan(msg).states[0]
        self.advance()

    def watch(self) -> None:
        """A vehicle owes its command of the tick just published: silent for the silence limit, it is lost."""
        if self.stepped < 0:
            return
        for i in self.commands.lose_behind(time.monotonic(), self.stepped):
            self.log.warning(f'tick {self.stepped}: uav{i} sent no command, {self.agents.why(i)}: '
                             f'it flies on at zero acceleration')

    def advance(self) -> None:
        """Publish every tick that is due (``due``) and whose commands are in (or not waited for)."""
        self.watch()
        while not self.finished and self.due(self.stepped + 1):
            k = self.stepped + 1
            if k > 0 and not self.fly(k):
                return
            self.publish_tick(k)

    def due(self, k: int) -> bool:
        """Whether tick k may be flown once its commands are in.

        In real time the leader's plan of tick k starts it (the leader keeps the clock). At --rate max
        the commands of tick k - 1 and the leader's plan of tick k - 1 (its input flies the reference)
        are all that tick k's odometry depends on: it goes out without waiting for the leader's plan of
        tick k, which waits for every agent's plan of tick k - 1 and so came one hop and the leader's
        turn later. Tick 0 waits for the leader (its first plan sets the run's clock).
        """
        if k in self.leader_inputs:
            return True
        return self.rate == 'max' and 0 < k <= self.cfg.ticks and k - 1 in self.leader_inputs

    def fly(self, k: int) -> bool:
        """Fly every vehicle from tick k-1 to k; False while --rate max still waits for commands."""
        got = self.commands.items.get(k - 1, {})
        planned = self.plans.get(k - 1, {})
        # --rate max waits for every live vehicle's command, and a quadrotor's plan with it; asked at every
        # command's arrival, the barrier's count settles most asks without a look at each vehicle
        if self.rate == 'max' and (not self.commands.complete(k - 1) or self.tracks_plans and any(
                i in got and i not in planned for i in self.agents.alive())):
            return False
        starts: dict[int, np.ndarray | None] = {}   # x*(0|k) of a tracking vehicle's new plan
        for i in self.cfg.ids:
            fresh = i in got
            if fresh:
                self.held[i] = got[i]
            elif i in self.agents.lost:
                self.held[i] = np.zeros(3)
            else:
                self.held_ticks += 1
            # a held command continues the last setpoint; a new one starts from its plan (if it has come)
            starts[i] = planned.get(i) if fresh else None
            if self.tracks_plans and fresh and starts[i] is None:
                self.late_plans += 1
        self.fleet.step(self.held, starts)
        self.reference.step(self.leader_inputs[k - 1])
        self.commands.take(k - 1)
        self.plans.pop(k - 1, None)
        self.leader_inputs.pop(k - 1, None)
        return True

    def publish_tick(self, k: int) -> None:
        assert self.clock is not None      # a tick is flown on the leader's plan of it
        self.running()          # as every node once it flies: its READY heartbeat stops
        stamp = time_of(self.clock.stamp_ns(k))
        # the bytes written directly (rclpy's message and serializer cost several times more)
        # the agents' odometry first: each waits for its own to solve the tick (the truth is the observers')
        for i in self.fleet.state:
            report, attitude = self.fleet.report(i)     # one draw of the odometry noise
            self.odom_pubs[i].publish(report_to_odometry_cdr(i, report, stamp, attitude))
        self.odom_pubs[0].publish(state_to_odometry_cdr(0, self.reference.odometry(), stamp))
        self.truth_pubs[0].publish(state_to_odometry_cdr(0, self.reference.state, stamp))
        for i, state in self.fleet.state.items():
            self.truth_pubs[i].publish(state_to_odometry_cdr(i, state, stamp, self.fleet.attitude(i)))
        self.stepped = self.last_tick = k
        if k >= self.cfg.ticks:
            held = (f'{self.held_ticks} vehicle-ticks on a held command ({self.late_commands} commands came late)'
                    if self.held_ticks else '')
            unplanned = f'{self.late_plans} vehicle-ticks without their plan' if self.late_plans else ''
            self.finish('; '.join(filter(None, (f'ticks 0..{k} flown', held, unplanned, self.agents.summary()))),
                        [*self.odom_pubs.values(), *self.truth_pubs.values()],
                        RunCounts(held_ticks=self.held_ticks, lost=dict(self.agents.lost)))


def main(args: list[str] | None = None) -> int:
    return run_node(WorldNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
