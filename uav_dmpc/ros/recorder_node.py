"""Records every topic of a run to a rosbag2 (mcap) bag: serialized messages as received
(raw subscriptions, nothing re-encoded), closed and valid on a normal end, Ctrl-C,
SIGTERM or a crashed peer. It ends by itself once every per-tick topic holds its
K+1 messages, and logs the counts it wrote.
"""
import time

from std_msgs.msg import String
from uav_dmpc_msgs.msg import AgentStatus, PredictedTrajectory, SwarmMetrics
from visualization_msgs.msg import MarkerArray

from ..bag import BagWriter, run_topics
from . import topics
from .qos import LATCHED_QOS, STATUS_QOS, TICK_QOS
from .swarm_node import SwarmNode, run_node

CLASSES = {'uav_dmpc_msgs/msg/PredictedTrajectory': PredictedTrajectory,
           'uav_dmpc_msgs/msg/SwarmMetrics': SwarmMetrics, 'uav_dmpc_msgs/msg/AgentStatus': AgentStatus,
           'visualization_msgs/msg/MarkerArray': MarkerArray, 'std_msgs/msg/String': String}


class RecorderNode(SwarmNode):
    def __init__(self):
        super().__init__('recorder', 0)
        self._declare('bag', '', 'the bag folder to write (must not exist)')
        path = self.get_parameter('bag').value
        if not path:
            from ..core.errors import ConfigError
            raise ConfigError('parameter bag', 'bag', 'is not set')
        self.topic_types = run_topics(self.cfg.ids)
        self.writer = BagWriter(path, self.topic_types)
        self.per_tick = [t for t in self.topic_types if t not in (topics.STATUS, topics.CONFIG)]
        for topic, (msgtype, _) in self.topic_types.items():
            qos = STATUS_QOS if topic == topics.STATUS else LATCHED_QOS if topic == topics.CONFIG else TICK_QOS
            sub = self.create_subscription(CLASSES[msgtype], topic, self._callback(topic), qos, raw=True)
            if topic != topics.STATUS:
                self.expect(sub, 1)
        self.start_heartbeat()

    def _callback(self, topic):
        def on_message(data):
            self.writer.write(topic, time.time_ns(), data)
            # per-tick data exist only once the leader started tick 0, i.e. after it heard us READY;
            # the latched /swarm/config may come earlier and must not end the heartbeat
            if self.state != AgentStatus.STATE_RUNNING and topic in self.per_tick:
                self.publish_status(AgentStatus.STATE_RUNNING)
            if topic in self.per_tick and all(self.writer.counts[t] >= self.cfg.ticks + 1 for t in self.per_tick):
                self.finished = True
        return on_message

    def on_exit(self):
        self.writer.close()
        counts = ', '.join(f'{t} {n}' for t, n in self.writer.counts.items())
        self.get_logger().info(f'bag {self.writer.path} closed: {counts}')


def main(args=None):
    return run_node(RecorderNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
