"""Records every topic of a run to a rosbag2 (mcap) bag.

Serialized messages as received (raw subscriptions, nothing re-encoded), closed and valid on
a normal end, Ctrl-C, SIGTERM or a crashed peer. It ends by itself once every per-tick topic
holds its K+1 messages, and logs the counts it wrote.
"""
from __future__ import annotations

import time
from collections.abc import Callable

from uav_dmpc_msgs.msg import AgentStatus

from ..core.errors import ConfigError
from ..storage.bag import BagWriter
from . import interface
from .swarm_node import SwarmNode, run_node


class RecorderNode(SwarmNode):
    def __init__(self) -> None:
        super().__init__('recorder', 0)
        self._declare('bag', '', 'the bag folder to write (must not exist)')
        path = self.get_parameter('bag').value
        if not path:
            raise ConfigError('parameter bag', 'bag', 'is not set')
        run_topics = interface.run_topics(self.cfg.ids)
        # the bag's metadata records each topic with the QoS its publishers offer (the interface's)
        self.writer = BagWriter(path, {t.name: (t.type_name, t.qos.offered()) for t in run_topics})
        self.per_tick = [t.name for t in run_topics if t.per_tick]
        for topic in run_topics:
            sub = self.subscribe(topic, self._callback(topic.name), raw=True)
            if topic is not interface.STATUS:
                self.expect(sub, 1)
        self.start_heartbeat()

    def _callback(self, topic: str) -> Callable[[bytes], None]:
        def on_message(data: bytes) -> None:
            self.writer.write(topic, time.time_ns(), data)
            # per-tick data exist only once the leader started tick 0, i.e. after it heard us READY;
            # the latched /swarm/config may come earlier and must not end the heartbeat
            if self.state != AgentStatus.STATE_RUNNING and topic in self.per_tick:
                self.publish_status(AgentStatus.STATE_RUNNING)
            if topic in self.per_tick and all(self.writer.counts[t] >= self.cfg.ticks + 1 for t in self.per_tick):
                self.finished = True
        return on_message

    def on_exit(self) -> None:
        self.writer.close()
        counts = ', '.join(f'{t} {n}' for t, n in self.writer.counts.items())
        self.get_logger().info(f'bag {self.writer.path} closed: {counts}')


def main(args: list[str] | None = None) -> int:
    return run_node(RecorderNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
