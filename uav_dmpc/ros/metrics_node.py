"""Scores the swarm live.

E1,1, E1,2, E2, E3 and the comparison metrics of each tick from the UAVs' published states
on /swarm/metrics, the swarm as markers on /swarm/markers, and (parameter out_dir) the
run's trajectories.csv and metrics.csv, written also on Ctrl-C.

A tick is scored when the leader's and every agent's tick-k message are in. In real
time, a tick still incomplete when tick k+2 begins is scored with the UAVs present
(num_uavs < num_uavs_expected says so). With the built-in world (parameter ground_truth) the
metrics and the record hold the vehicles' true states from /uav{i}/ground_truth, not the
odometry the agents planned from; a tick also waits for those.
"""
from __future__ import annotations

import functools
import time
from typing import Any

from builtin_interfaces.msg import Time

from ..core.barrier import TickBarrier
from ..core.liveness import Liveness, silence_limit
from ..core.metrics import SwarmEvaluator
from ..core.mission import Command
from ..core.plan import Plan
from ..core.records import RunRecord
from ..core.ticks import TickClock
from ..storage.records import write_events, write_record
from . import interface
from .cdr import FrameHeader
from .conversions import metrics_to_msg, msg_to_plan, odometry_to_state, stamp_ns
from .markers import swarm_markers_cdr
from .swarm_node import RunCounts, SwarmNode, run_node
from .validation import TICK_WINDOW, DropKind, Problem


class MetricsNode(SwarmNode):
    def __init__(self) -> None:
        super().__init__('metrics', 0)
        self._declare('out_dir', '', 'write trajectories.csv and metrics.csv here at the end ("" = none)')
        self._declare('ground_truth', False, 'score the true states on /uav{i}/ground_truth (the built-in world)')
        cfg = self.cfg
        self.use_truth = bool(self.get_parameter('ground_truth').value)
        self.truth: dict[int, dict[int, Any]] = {}     # tick -> {uav: true x(k)}
        self.early: list[tuple[int, Any]] = []         # truths that came before the leader's first plan
        self.clock: TickClock | None = None            # the run's, from the leader's first plan
        if self.use_truth:
            for uav in cfg.ids:
                topic = interface.ground_truth(uav)
                self.expect(self.subscribe_odometry(topic, functools.partial(self.on_truth, uav)), topic)
        self.out_dir = self.get_parameter('out_dir').value
        self.evaluator = SwarmEvaluator(cfg)
        self.record = RunRecord(cfg.dt)
        self.pub = self.publisher(interface.METRICS)
        self.marker_pub = self.publisher(interface.MARKERS)
        self.expect(self.pub, interface.METRICS)
        self.expect(self.marker_pub, interface.MARKERS)
        for uav in (0, *cfg.ids):
            topic = interface.trajectory(uav)
            self.expect(self.subscribe_plans(uav, functools.partial(self.on_plan, uav)), topic)
        self.taken: set[tuple[int, int]] = set()                        # (tick, uav) of every plan used
        self.scored = -1
        # a tick is scored once every live UAV's plan is in; a UAV dead, or silent for the silence limit, is lost
        self.uavs = Liveness((0, *cfg.ids), silence_limit(cfg, self.rate))
        self.pending: TickBarrier[tuple[Plan, FrameHeader]] = TickBarrier(self.uavs)   # tick -> {uav: (Plan, header)}
        # the commands applied (scripted and live) and refused, with their ticks, for events.csv
        self.command_events: list[tuple[int, int, str, str]] = []
        self.follow_commands(self.on_command, self.on_refused)
        self.obstacle_markers = len(cfg.obstacles)
        self.watch_exits(self.uavs, self.watch_uavs)
        self.create_timer(0.1, self.watch_uavs)
        self.start_heartbeat()

    def on_plan(self, uav_id: int, msg: Any) -> None:
        taken = (int(msg.tick), uav_id) in self.taken
        # any past tick of the run (a respawned or frozen agent publishes the ticks it flew unsolved, late,
        # and the record keeps them), future ones within the window; at --rate max any: the leader ticks as
        # fast as the agents solve and waits for no scoring, so this node may fall far behind a small swarm
        ticks = (0, self.cfg.ticks if self.rate == 'max' else self.ticks_around(self.scored + 1)[1])
        if not self.plan_ok(msg, uav_id, ticks, duplicate=taken):
            return
        self.taken.add((int(msg.tick), uav_id))
        if uav_id == 0 and self.clock is None:
            self.clock = TickClock.from_stamp(self.cfg.dt, int(msg.tick), stamp_ns(msg.header.stamp))
            for held in self.early:
                self.on_truth(*held)
            self.early.clear()
        self.uavs.heard(uav_id)           # a late plan is slow, not lost
        if self.uavs.rejoin(uav_id, int(msg.tick)):
            self.log.warning(f'uav{uav_id} is back (tick {msg.tick}): scored again')
        if msg.tick <= self.scored:
            # its tick was already scored without it: keep its row, say that the metric misses it
            self.record.add_plan(msg_to_plan(msg), self.truth.get(int(msg.tick), {}).get(uav_id))
            self.log.warning(f'tick {msg.tick}: plan of UAV {msg.uav_id} came after the tick was scored')
            return
        self.running()
        self.pending.add(int(msg.tick), uav_id, (msg_to_plan(msg), msg.header))
        self.score_ready()

    def on_truth(self, uav_id: int, msg: Any) -> None:
        if self.clock is None:
            self.early.append((uav_id, msg))
            return
        sender = self.topic_name(interface.ground_truth(uav_id).name)
        tick = self.clock.tick_of(stamp_ns(msg.header.stamp))
        if tick is None or not 0 <= tick <= self.cfg.ticks:
            offset = self.clock.offset(stamp_ns(msg.header.stamp))
            self.drop(sender, Problem(DropKind.STAMP,
                                      f'a ground truth stamped at no tick of this run ({offset:.3f} ticks)'))
            return
        try:
            self.truth.setdefault(tick, {})[uav_id] = odometry_to_state(msg)
        except ValueError as exc:
            self.drop(sender, Problem(DropKind.NOT_FINITE, str(exc)))
            return
        self.score_ready()

    def on_command(self, command: Command, detail: str) -> None:
        """A live command, recorded at the tick the swarm flies it from; scored against from that tick.

        (from the next tick scored, if it came after its tick was scored: real time, overdue ticks)
        """
        self.evaluator.scene.command(command)
        late = f'; scored from tick {self.scored + 1}' if command.tick <= self.scored else ''
        self.command_events.append((command.tick, 0, f'command {command.kind}', f'live: {detail}{late}'))
        self.score_ready()

    def on_refused(self, msg: Any) -> None:
        self.command_events.append((int(msg.tick), 0, f'refused {msg.kind}', str(msg.detail)))

    def commands_in(self, tick: int) -> bool:
        """The live commands the leader issued up to ``tick`` have come (its plan of the tick counts them)."""
        got = self.pending.items.get(tick, {})
        return 0 not in got or got[0][0].command_count <= self.commands_heard_count

    def truth_in(self, tick: int) -> bool:
        return not self.use_truth or all(u in self.truth.get(tick, {}) for u in self.pending.items[tick] if u)

    def watch_uavs(self) -> None:
        ticks = self.pending.pending()
        if not ticks:
            return
        # the tick to score next: who has not sent it is behind
        for i in self.pending.lose_behind(time.monotonic(), ticks[0]):
            self.log.warning(f'tick {self.scored + 1}: uav{i} {self.uavs.why(i)}: lost, '
                             f'scoring the UAVs alive')
            self.score_ready()

    def score_ready(self) -> None:
        """Score, in order, the ticks every live UAV has sent (in real time also those two ticks overdue)."""
        ticks = self.pending.pending()
        for tick in ticks:
            complete = self.pending.complete(tick) and self.truth_in(tick) and self.commands_in(tick)
            overdue = self.rate == 'realtime' and self.pending.has(tick, 0) and ticks[-1] >= tick + 2
            if complete or overdue:
                self.score(tick)
            else:
                break

    def score(self, tick: int) -> None:
        got = self.pending.take(tick)
        plans = {uav: p for uav, (p, _) in got.items()}
        hdr = got[0][1] if 0 in got else next(iter(got.values()))[1]
        truth = self.truth.get(tick, {})
        states = {uav: truth.get(uav, p.state) for uav, p in plans.items() if uav}
        # the record keeps every plan that came in time, scored or not (the late ones are kept too)
        for uav, p in plans.items():
            self.record.add_plan(p, truth.get(uav))
        if 0 not in plans or not states:
            self.log.warning(f'tick {tick}: nothing to score ({sorted(plans)})')
            self.scored = tick
            return
        scene = self.evaluator.scene
        value = self.evaluator.evaluate(plans[0].state, states, tick, plans[0].states)
        # the scripted commands of this tick (the live ones are recorded as they come)
        flown = [c for c in self.cfg.commands if c.tick == tick]
        self.command_events.extend((tick, 0, f'command {c.kind}', c.describe()) for c in flown)
        if value.num_uavs < len(self.cfg.uavs):
            self.log.warning(f'tick {tick}: scored with {value.num_uavs}/{len(self.cfg.uavs)} UAVs')
        msg = metrics_to_msg(tick, self.cfg.dt, value, len(self.cfg.uavs), run_id=self.run_id)
        msg.header.stamp = Time(sec=hdr.stamp.sec, nanosec=hdr.stamp.nanosec)
        self.pub.publish(msg)
        # serialized here (ros.cdr): rclpy's message of 22 markers and 231 points cost ~9x as much
        self.marker_pub.publish(swarm_markers_cdr(hdr, plans, scene.obstacle_positions(tick)[:, 0], self.cfg.safety,
                                              radii=scene.radii, gone=self.obstacle_markers))
        self.obstacle_markers = max(self.obstacle_markers, len(scene.obstacles))
        self.truth.pop(tick - TICK_WINDOW, None)
        self.record.add_metrics(tick, value)
        self.scored = tick
        self.last_tick = tick
        if tick >= self.cfg.ticks:
            self.finish('; '.join(filter(None, (f'{tick + 1} ticks scored', self.uavs.summary()))),
                        [self.pub, self.marker_pub], RunCounts(lost=dict(self.uavs.lost)))

    def on_exit(self) -> None:
        if self.out_dir:
            write_record(self.record, self.out_dir)
            write_events([*self.uavs.events, *self.command_events], self.out_dir)


def main(args: list[str] | None = None) -> int:
    return run_node(MetricsNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
