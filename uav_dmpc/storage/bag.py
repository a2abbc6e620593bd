"""rosbag2 bags through the `rosbags` library (pure Python: no rclpy needed to write or read them).

The bags are mcap, with every message definition embedded (the uav_dmpc_msgs types are
registered from their installed .msg files), so `ros2 bag info/play` and Foxglove read them.
"""
from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import rosbags.rosbag2.writer as _rosbags_writer
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from ..core.errors import BagError
from .share import share_dirs

MSG_PACKAGE = 'uav_dmpc_msgs'


class _QosDump:
    """A rosbags QoS dumper, memoised per distinct list: the same text, once.

    rosbags renders a connection's QoS list through ruamel.yaml when it is added and again at close:
    0.41 s of a recorder's 0.63 s start under cProfile (48 topics), for 4 distinct lists. The writer
    looks the dumper up in its module at each call, so it is replaced there.
    """

    def __init__(self, dump: Callable[[list[Qos]], str]) -> None:
        self.dump = dump
        self.texts: dict[tuple[Qos, ...], str] = {}

    def __call__(self, qos: Sequence[Qos]) -> str:
        key = tuple(qos)
        if key not in self.texts:
            self.texts[key] = self.dump(list(key))
        return self.texts[key]


def _memoise_qos_dumps() -> None:
    for name in ('dump_qos_v8', 'dump_qos_v9'):
        dump = getattr(_rosbags_writer, name, None)
        if dump is not None and not isinstance(dump, _QosDump):
            setattr(_rosbags_writer, name, _QosDump(dump))


_memoise_qos_dumps()

_TYPESTORE: Typestore | None = None


def offered_qos(depth: int, transient_local: bool) -> Qos:
    """A publisher's QoS as rosbag2 stores it in a connection's offered_qos_profiles (reliable)."""
    never = QosTime(0, 0)
    return Qos(QosHistory.KEEP_LAST, depth, QosReliability.RELIABLE,
               QosDurability.TRANSIENT_LOCAL if transient_local else QosDurability.VOLATILE,
               never, never, QosLiveliness.AUTOMATIC, never, False)


def msg_dir() -> Path:
    """Where the .msg files of uav_dmpc_msgs are: the install prefix, else the source tree."""
    for d in share_dirs(MSG_PACKAGE):
        if list((d / 'msg').glob('*.msg')):
            return d / 'msg'
    raise BagError(f'the .msg files of {MSG_PACKAGE} are not installed (run `make setup` or source a colcon install)')


def typestore() -> Typestore:
    """The ROS 2 Jazzy type store with every uav_dmpc_msgs type registered."""
    global _TYPESTORE
    if _TYPESTORE is None:
        store = get_typestore(Stores.ROS2_JAZZY)
        types: dict[str, Any] = {}
        for path in sorted(msg_dir().glob('*.msg')):
            types.update(get_types_from_msg(path.read_text(), f'{MSG_PACKAGE}/msg/{path.stem}'))
        store.register(types)
        _TYPESTORE = store
    return _TYPESTORE


class BagWriter:
    """A new rosbag2 (mcap) bag that takes serialized CDR messages as they come."""

    def __init__(self, path: str | Path, topics: Mapping[str, tuple[str, Qos]]) -> None:
        """Open a bag at ``path`` (a folder that must not exist) with ``topics``: name -> (type, offered QoS)."""
        path = Path(path)
        if path.exists():
            raise BagError(f'{path} exists already; a bag is written into a new folder')
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            self._writer = Writer(path, version=8, storage_plugin=StoragePlugin.MCAP)
            self._writer.open()
        except OSError as exc:
            raise BagError(f'{path}: cannot write a bag there ({exc.strerror or exc})') from None
        self.path = path
        store = typestore()
        self._connections = {
            topic: self._writer.add_connection(topic, msgtype, typestore=store, offered_qos_profiles=[qos])
            for topic, (msgtype, qos) in topics.items()}
        self.counts = dict.fromkeys(topics, 0)
        self.closed = False

    def write(self, topic: str, timestamp_ns: int, data: bytes) -> None:
        self._writer.write(self._connections[topic], int(timestamp_ns), bytes(data))
        self.counts[topic] += 1

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            self._writer.close()


def is_bag(path: str | Path) -> bool:
    return (Path(path) / 'metadata.yaml').is_file()


def check_bag(path: str | Path) -> Path:
    """``path`` if it is a rosbag2 bag folder, else BagError saying what it is instead."""
    path = Path(path)
    if not path.exists():
        raise BagError(f'{path}: no such bag')
    if not is_bag(path):
        raise BagError(f'{path} is not a rosbag2 bag (no metadata.yaml)')
    return path


def read_bag(path: str | Path, topics: set[str] | None = None) -> Iterator[tuple[str, str, int, bytes]]:
    """(topic, msgtype, timestamp_ns, raw bytes) of every message, in time order; BagError if unreadable."""
    check_bag(path)
    try:
        with Reader(path) as reader:
            conns = [c for c in reader.connections if topics is None or c.topic in topics]
            for conn, timestamp, raw in reader.messages(connections=conns):
                yield conn.topic, conn.msgtype, timestamp, raw
    except BagError:
        raise
    except Exception as exc:   # noqa: BLE001 - rosbags raises many kinds on a damaged bag; name it, no traceback
        raise BagError(f'{path}: cannot read the bag ({type(exc).__name__}: {exc})') from None


def deserialize(raw: bytes, msgtype: str) -> Any:
    """A message of the bag as rosbags' dataclass (the same field names as the rclpy class)."""
    try:
        return typestore().deserialize_cdr(raw, msgtype)
    except BagError:
        raise
    except Exception as exc:   # noqa: BLE001 - a truncated or foreign payload
        raise BagError(f'cannot decode a {msgtype} message ({type(exc).__name__}: {exc})') from None
