"""The live view: every topic of a run served to the Foxglove app (bringup --foxglove [PORT]).

Raw subscriptions to the run's topics, their bytes relayed as they come (ros.foxglove), like
foxglove_bridge on a full ROS install. It is a node of the run: tick 0 waits until it has
matched the run's topics, so a viewer sees the run from its first tick. It stops a second
after the last tick's metrics, as the recorder does.
"""
from __future__ import annotations

import time
from collections.abc import Callable

from rclpy.serialization import deserialize_message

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
        self.relay = FoxgloveRelay(str(self.get_parameter('host').value), int(self.get_parameter('port').value),
                                   f'uav_dmpc run {self.run_id:#x}')
        self.get_logger().info(f'serving the run to Foxglove on ws://{self.get_parameter("host").value}:'
                               f'{self.relay.port}')
        topics = interface.run_topics(self.cfg.ids)
        vehicle = set(interface.vehicle_topics(self.cfg.ids))
        self.metrics_topic = self.resolve_topic_name(interface.METRICS.name)
        for topic in topics:
            name = self.resolve_topic_name(topic.name)
            self.relay.channel(name, topic.type_name)      # advertised now: a viewer sees every topic at once
            sub = self.subscribe(topic, self._callback(name, topic.type_name), raw=True)
            if topic is not interface.STATUS and topic not in vehicle:
                self.expect(sub, 1)
        self.start_heartbeat()

    def _callback(self, topic: str, msgtype: str) -> Callable[[bytes], None]:
        def on_message(data: bytes) -> None:
            self.relay.log(topic, msgtype, data, time.time_ns())
            if topic != self.metrics_topic or self.finished:
                return
            if self.state != AgentStatus.STATE_RUNNING:
                self.publish_status(AgentStatus.STATE_RUNNING)
            msg = deserialize_message(data, SwarmMetrics)
            if int(msg.run_id) == self.run_id and int(msg.tick) >= self.cfg.ticks:
                self.create_timer(GRACE, self.done)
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
