"""rosbag2 bags of uav_dmpc runs through the `rosbags` library (no rclpy needed to read them).

The bags are mcap, with every message definition embedded (custom types registered from
the .msg files of uav_dmpc_msgs), so `ros2 bag info/play` and Foxglove read them.
"""
import sys
from pathlib import Path

from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore, get_types_from_msg

CUSTOM_TYPES = ('PredictedTrajectory', 'SwarmMetrics', 'AgentStatus')
TRAJECTORY_TYPE = 'uav_dmpc_msgs/msg/PredictedTrajectory'
METRICS_TYPE = 'uav_dmpc_msgs/msg/SwarmMetrics'
STATUS_TYPE = 'uav_dmpc_msgs/msg/AgentStatus'
MARKERS_TYPE = 'visualization_msgs/msg/MarkerArray'
CONFIG_TYPE = 'std_msgs/msg/String'


def msg_dir():
    """Where the .msg files of uav_dmpc_msgs are: the install prefix, else this source tree."""
    for candidate in (Path(sys.prefix) / 'share' / 'uav_dmpc_msgs' / 'msg',
                      Path(__file__).resolve().parent.parent / 'msg_defs' / 'msg'):
        if (candidate / 'PredictedTrajectory.msg').exists():
            return candidate
    try:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory('uav_dmpc_msgs')) / 'msg'
    except Exception as exc:   # noqa: BLE001
        raise FileNotFoundError('the .msg files of uav_dmpc_msgs are not installed') from exc


_TYPESTORE = None


def typestore():
    """The ROS 2 Jazzy type store with the uav_dmpc_msgs types registered."""
    global _TYPESTORE
    if _TYPESTORE is None:
        store = get_typestore(Stores.ROS2_JAZZY)
        types = {}
        for name in CUSTOM_TYPES:
            types.update(get_types_from_msg((msg_dir() / f'{name}.msg').read_text(), f'uav_dmpc_msgs/msg/{name}'))
        store.register(types)
        _TYPESTORE = store
    return _TYPESTORE


def _qos(latched):
    never = QosTime(0, 0)
    return Qos(QosHistory.KEEP_LAST, 1 if latched else 100, QosReliability.RELIABLE,
               QosDurability.TRANSIENT_LOCAL if latched else QosDurability.VOLATILE,
               never, never, QosLiveliness.AUTOMATIC, never, False)


def run_topics(uav_ids):
    """topic -> (message type, latched) of every topic of a run."""
    from .ros import topics   # names only; topics.py imports nothing of rclpy
    out = {topics.trajectory(0): (TRAJECTORY_TYPE, False)}
    out.update({topics.trajectory(i): (TRAJECTORY_TYPE, False) for i in uav_ids})
    out.update({topics.METRICS: (METRICS_TYPE, False), topics.MARKERS: (MARKERS_TYPE, False),
                topics.STATUS: (STATUS_TYPE, True), topics.CONFIG: (CONFIG_TYPE, True)})
    return out


class BagWriter:
    """A rosbag2 (mcap) bag that takes serialized CDR messages as they come."""

    def __init__(self, path, topic_types):
        path = Path(path)
        if path.exists():
            raise FileExistsError(f'{path} exists; a bag is a new folder')
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path = path
        self._writer = Writer(path, version=8, storage_plugin=StoragePlugin.MCAP)
        self._writer.open()
        store = typestore()
        self._connections = {
            topic: self._writer.add_connection(topic, msgtype, typestore=store, offered_qos_profiles=[_qos(latched)])
            for topic, (msgtype, latched) in topic_types.items()}
        self.counts = dict.fromkeys(topic_types, 0)
        self.closed = False

    def write(self, topic, timestamp_ns, data):
        self._writer.write(self._connections[topic], int(timestamp_ns), bytes(data))
        self.counts[topic] += 1

    def close(self):
        if not self.closed:
            self.closed = True
            self._writer.close()


def read_bag(path, topics=None):
    """(topic, msgtype, timestamp_ns, raw bytes) of every message, in time order."""
    with Reader(path) as reader:
        conns = [c for c in reader.connections if topics is None or c.topic in topics]
        for conn, timestamp, raw in reader.messages(connections=conns):
            yield conn.topic, conn.msgtype, timestamp, raw


def deserialize(raw, msgtype):
    return typestore().deserialize_cdr(raw, msgtype)
