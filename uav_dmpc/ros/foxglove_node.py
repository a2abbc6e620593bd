"""The live view: every topic of a run served to the Foxglove app (bringup --foxglove [PORT]).

Raw subscriptions to the run's topics, their bytes relayed as they come (ros.foxglove), like
foxglove_bridge on a full ROS install, except that what the nodes would drop is not shown:
plans must pass the checks every node applies (ros.validation), metrics and status must carry
this run's id; the drops are counted and reported. (Markers, odometry and commands carry no
run id and go through as they are.) It is a node of the run: tick 0 waits until it has
matched the run's topics, so a viewer sees the run from its first tick. It stops a second
after the last tick's metrics, as the recorder does.
"""
from __future__ import annotations

import time
from collections.abc import Callable

from uav_dmpc_msgs.msg import AgentStatus, SwarmMetrics

from . import interface
from .foxglove import DEFAULT_HOST, DEFAULT_PORT, FoxgloveRelay
from .swarm_node import SwarmNode, run_node

GRACE = 1.0   # s after the last tick's metrics for the plans still in flight


class FoxgloveNode(SwarmNode):
    def __init__(self) -> None:
        super().__init__('foxglove', 0)
        self._declare('port', DEFAULT_PORT, 'the Foxglove WebSocket port (0: any free one)')
        self._declare('host', DEFAULT_HOST, 'the address to serve on (127.0.0.1: this machine only)')
        topics = interface.run_topics(self.cfg.ids)
        vehicle = set(interface.vehicle_topics(self.cfg.ids))
        self.relay = FoxgloveRelay(str(self.get_parameter('host').value), int(self.get_parameter('port').value),
                                   f'uav_dmpc run {self.run_id:#x}',        # every topic advertised at once
                                   [(self.resolve_topic_name(t.name), t.type_name) for t in topics])
        self.log.info(f'serving the run to Foxglove on ws://{self.get_parameter("host").value}:'
                      f'{self.relay.port}')
        self.metrics_topic = self.resolve_topic_name(interface.METRICS.name)
        self.plan_topics = {self.resolve_topic_name(interface.trajectory(i).name): i for i in (0, *self.cfg.ids)}
        self.status_topics = {self.resolve_topic_name(t.name) for t in (interface.STATUS, interface.EXITS)}
        self.shown: set[tuple[str, int]] = set()     # (plan topic, tick) already relayed
        for topic in topics:
            name = self.resolve_topic_name(topic.name)
            sub = self.subscribe(topic, self._callback(name, topic.type_name), raw=True)
            if topic not in interface.UNAWAITED and topic not in vehicle:
                self.expect(sub, topic)
        self.start_heartbeat()

    def shows(self, topic: str, data: bytes) -> bool:
        """Whether a message is this run's and valid, as the nodes judge it (drops counted)."""
        if topic in self.plan_topics:
            plan = self.read_plan(topic, data)      # from its bytes, too long ones dropped unread, as every node
            return plan is not None and self.first_of_run(topic, self.plan_topics[topic], plan, self.shown)
        if topic in self.status_topics:
            msg = self.decode(topic, AgentStatus, data)
            return msg is not None and self.of_this_run(msg, topic)
        if topic == self.metrics_topic:
            msg = self.decode(topic, SwarmMetrics, data)
            if msg is None or not self.of_this_run(msg, topic):
                return False
            self.on_metrics(int(msg.tick))
        return True

    def on_metrics(self, tick: int) -> None:
        """The run is on (RUNNING); a second after its last tick's metrics this node is done."""
        if self.finished:
            return
        self.running()
        if tick >= self.cfg.ticks:
            self.create_timer(GRACE, self.done)

    def _callback(self, topic: str, msgtype: str) -> Callable[[bytes], None]:
        def on_message(data: bytes) -> None:
            if self.shows(topic, data):
                self.relay.log(topic, msgtype, data, time.time_ns())
        return on_message

    def done(self) -> None:
        if not self.finished:
            counts = sum(self.relay.counts.values())
            self.finish(f'{counts} messages on {len(self.relay.counts)} topics served to Foxglove', [])

    def on_exit(self) -> None:
        self.relay.close()


def main(args: list[str] | None = None) -> int:
    return run_node(FoxgloveNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
