"""Records every topic of a run to a rosbag2 (mcap) bag.

Serialized messages as received (raw subscriptions, nothing re-encoded), closed and valid on
a normal end, Ctrl-C, SIGTERM or a crashed peer. Only this run's messages enter the bag: plans,
metrics and status carry the run id; the markers must bear one of this run's tick stamps (the
leader's epoch + k dt) and the configuration must be the one this run flies. It ends by itself once every per-tick topic
holds its K+1 messages, or a second after /swarm/metrics holds them or the metrics node said DONE
(a lost UAV sends no more plans; a tick with nothing to score has no metrics), and logs the counts
it wrote.
"""
from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from nav_msgs.msg import Odometry
from std_msgs.msg import String

from uav_dmpc_msgs.msg import AgentStatus, SwarmMetrics

from ..core.errors import ConfigError
from ..core.ticks import TickClock
from ..storage.bag import BagWriter
from . import interface
from .cdr import Stamp, read_accel_stamped, read_odometry
from .conversions import config_to_msg
from .markers import read_marker_stamps
from .swarm_node import SwarmNode, run_node
from .validation import DropKind, Problem

GRACE = 1.0   # s after the last tick's metrics (or the metrics' DONE) for the plans still in flight


class RecorderNode(SwarmNode):
    def __init__(self) -> None:
        super().__init__('recorder', 0)
        self._declare('bag', '', 'the bag folder to write (must not exist)')
        path = self.get_parameter('bag').value
        if not path:
            raise ConfigError('parameter bag', 'bag', 'is not set')
        run_topics = interface.run_topics(self.cfg.ids)
        full = {t.name: self.resolve_topic_name(t.name) for t in run_topics}   # in the run's namespace
        # the bag's metadata records each topic with the QoS its publishers offer (the interface's)
        self.writer = BagWriter(path, {full[t.name]: (t.type_name, t.qos.offered()) for t in run_topics})
        try:
            self.per_tick = [full[t.name] for t in run_topics if t.per_tick]
            self.plan_topics = {full[interface.trajectory(i).name]: i for i in (0, *self.cfg.ids)}
            self.metrics_topic = full[interface.METRICS.name]
            self.status_topic = full[interface.STATUS.name]
            self.ending = False                        # the grace for the plans in flight has begun
            self.taken: set[tuple[str, int]] = set()   # (topic, tick) of every plan written
            self.clock: TickClock | None = None        # of this run's tick stamps, from the leader's first plan
            self.started_ns = self.now_ns()     # the stamps' clock (use_sim_time: /clock, 0 before the first)
            self.held: list[tuple[str, bytes]] = []    # markers that came before it: (topic, data)
            self.config_text = config_to_msg(self.cfg).data
            self.classes = {full[interface.METRICS.name]: SwarmMetrics, full[interface.STATUS.name]: AgentStatus,
                            full[interface.EXITS.name]: AgentStatus, full[interface.CONFIG.name]: String}
            self.markers_topic = full[interface.MARKERS.name]
            vehicle_topics = interface.vehicle_topics(self.cfg.ids)
            # odometry and commands (32 a tick in the paper's run): read from their bytes, as the nodes read them
            self.readers: dict[str, tuple[str, Callable[[bytes], Any]]] = {
                full[t.name]: (t.type_name, read_odometry if t.msg_class is Odometry else read_accel_stamped)
                for t in vehicle_topics}
            # the markers (~4 kB a tick), walked for their stamps: rclpy built an object per marker and point
            self.readers[self.markers_topic] = (interface.MARKERS.type_name, read_marker_stamps)
            self.leader_topic = full[interface.trajectory(0).name]
            for topic in run_topics:
                sub = self.subscribe(topic, self._callback(full[topic.name]), raw=True, depth=interface.RECORDER_DEPTH)
                # the vehicles may be external and start at any time: their topics are recorded, not waited for
                if topic not in interface.UNAWAITED and topic not in vehicle_topics:
                    self.expect(sub, topic)
            self.start_heartbeat()
        except BaseException:
            self.writer.close()      # stopped while starting: the bag begun is still a valid (empty) bag
            raise

    def valid(self, topic: str, data: bytes) -> Any | None:
        """A message of this run (for a plan, valid and the first of its tick) as read, or None: not recorded.

        What is read is returned, so nothing is decoded twice (a status is looked at again in record()).
        """
        if topic in self.plan_topics:
            plan = self.read_plan(topic, data)      # from its bytes (ros.cdr), as every node reads plans
            if plan is None or not self.first_of_run(topic, self.plan_topics[topic], plan, self.taken):
                return None
            if topic == self.leader_topic and self.clock is None:
                self.clock = TickClock.from_stamp(self.cfg.dt, int(plan.tick), _ns(plan.header.stamp))
            return plan
        if topic in self.readers:
            msg = self.read_bytes(topic, *self.readers[topic], data)
            if msg is None:
                return None
            if self.clock is None:      # they follow the leader's plan of their tick: held until it comes
                self.held.append((topic, data))
                return None
            if topic == self.markers_topic:
                return msg if self.marker_of_this_run(topic, msg, self.clock) else None
            return msg if self.in_this_run(topic, msg.header.stamp, self.clock) else None
        cls = self.classes.get(topic)
        if cls is None:
            return data
        msg = self.decode(topic, cls, data)
        if msg is None:
            return None
        if cls is String:
            if msg.data != self.config_text or self.writer.counts[topic]:
                self.drop(topic, Problem(DropKind.CONFIG,
                                         'a configuration that is not the one this run flies, or again'))
                return None
            return msg
        return msg if self.of_this_run(msg, topic) else None

    def marker_of_this_run(self, topic: str, stamps: tuple[Stamp, ...], clock: TickClock) -> bool:
        """Markers (their stamps, ros.markers.read_marker_stamps) of a tick of this run: the first one's says."""
        if not stamps:
            return True
        tick = clock.tick_of(_ns(stamps[0]))
        if tick is None or not 0 <= tick <= self.cfg.ticks:
            self.drop(topic, Problem(DropKind.STAMP, 'markers not stamped with a tick of this run'))
            return False
        return True

    def in_this_run(self, topic: str, stamp: Any, clock: TickClock) -> bool:
        """Odometry and commands have no run id: they must be stamped between this recorder's start and the end."""
        end = clock.stamp_ns(self.cfg.ticks + 5)
        if not self.started_ns - 1_000_000_000 <= _ns(stamp) <= end:
            self.drop(topic, Problem(DropKind.STAMP, 'odometry or command not stamped within this run'))
            return False
        return True

    def _callback(self, topic: str) -> Callable[[bytes], None]:
        def on_message(data: bytes) -> None:
            self.record(topic, data)
            while self.held and self.clock is not None:
                self.record(*self.held.pop(0))
        return on_message

    def record(self, topic: str, data: bytes) -> None:
        msg = self.valid(topic, data)
        if msg is None:
            return
        self.writer.write(topic, time.time_ns(), data)
        # per-tick data exist only once the leader started tick 0, i.e. after it heard us READY;
        # the latched /swarm/config may come earlier and must not end the heartbeat
        if topic in self.per_tick:
            self.running()
        if self.finished:
            return
        if topic == self.status_topic:
            # the metrics node is done with every tick, also those it had nothing to score and so did
            # not publish (a clean clone's slowed sim-time run: 32 of 41, and this recorder waited for good)
            if msg.node_name == 'metrics' and msg.state == AgentStatus.STATE_DONE:
                self.end_after_grace()
            return
        if topic not in self.per_tick:
            return
        if all(self.writer.counts[t] >= self.cfg.ticks + 1 for t in self.per_tick):
            self.finish(f'{self.cfg.ticks + 1} ticks recorded', [])
        elif topic == self.metrics_topic and self.writer.counts[topic] >= self.cfg.ticks + 1:
            self.end_after_grace()

    def end_after_grace(self) -> None:
        """The last tick is scored: plans still in flight get GRACE, lost UAVs send none."""
        if not self.ending:
            self.ending = True
            self.create_timer(GRACE, self.finish_incomplete)

    def finish_incomplete(self) -> None:
        if not self.finished:
            short = [t for t in self.per_tick if self.writer.counts[t] < self.cfg.ticks + 1]
            self.finish(f'{self.cfg.ticks + 1} ticks recorded, fewer on {", ".join(short)}', [])

    def on_exit(self) -> None:
        self.writer.close()
        counts = ', '.join(f'{t} {n}' for t, n in self.writer.counts.items())
        self.log.info(f'bag {self.writer.path} closed: {counts}')


def _ns(stamp: Any) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def main(args: list[str] | None = None) -> int:
    return run_node(RecorderNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
