"""The run over the Foxglove WebSocket protocol (foxglove-sdk), as foxglove_bridge serves it.

Every topic becomes a channel with its ROS 2 schema (``ros2msg``: the message definition and
its dependencies, as MCAP stores them) and its messages go out as the CDR bytes received,
nothing re-encoded, so the Foxglove app shows /swarm/markers in its 3D panel, plots
/swarm/metrics and lists the plans as it would from a full ROS install. The live view
(``bringup --foxglove``) and ``replay --foxglove`` both serve through ``FoxgloveRelay``;
``layout()`` is the panel layout shipped as config/foxglove_layout.json.
"""
from __future__ import annotations

import json
from collections.abc import Iterable
from typing import Any

from ..core.errors import InputError
from ..storage.bag import typestore

DEFAULT_PORT = 8765
DEFAULT_HOST = '127.0.0.1'   # localhost unless asked: the protocol has no authentication


class FoxgloveRelay:
    """A Foxglove WebSocket server and one channel per topic, created on the topic's first message.

    The SDK's server listens on a private loopback port; clients connect to ``port`` on ``host``,
    where a ``ProtocolFront`` speaks both subprotocol names (ros.ws_front).
    """

    def __init__(self, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT, name: str = 'uav_dmpc',
                 topics: Iterable[tuple[str, str]] = ()) -> None:
        import foxglove

        from .ws_front import ProtocolFront
        self._foxglove = foxglove
        self.channels: dict[str, Any] = {}
        self.counts: dict[str, int] = {}
        # (topic, type) known now are advertised before any client can connect: a client then gets
        # them all in its first advertisement, none raced against its registration (a viewer once
        # had its subscription to an advertised channel refused as unknown, in 1 clean-clone run of 6)
        for topic, msgtype in topics:
            self.channel(topic, msgtype)
        try:
            self.server = foxglove.start_server(name=name, host='127.0.0.1', port=0)
        except Exception as exc:   # noqa: BLE001 - the SDK raises its own error types for a bind failure
            raise InputError(f'cannot start the Foxglove server on a loopback port ({exc})') from None
        try:
            self.front = ProtocolFront(host, port, int(self.server.port))
        except InputError:
            self.server.stop()
            raise

    @property
    def port(self) -> int:
        return self.front.port

    def channel(self, topic: str, msgtype: str) -> Any:
        """The channel of ``topic`` (type ``pkg/msg/Name``), advertised with its ros2msg schema."""
        if topic not in self.channels:
            definition, _ = typestore().generate_msgdef(msgtype, ros_version=2)
            schema = self._foxglove.Schema(name=msgtype, encoding='ros2msg', data=definition.encode())
            self.channels[topic] = self._foxglove.Channel(topic, message_encoding='cdr', schema=schema)
            self.counts[topic] = 0
        return self.channels[topic]

    def log(self, topic: str, msgtype: str, data: bytes, time_ns: int) -> None:
        """Send one serialized message (CDR, as received from DDS or read from a bag)."""
        self.channel(topic, msgtype).log(bytes(data), log_time=int(time_ns))
        self.counts[topic] += 1

    def close(self) -> None:
        self.front.close()
        for channel in self.channels.values():
            channel.close()
        self.server.stop()


def layout(namespace: str = '') -> dict[str, Any]:
    """The Foxglove layout of a run: the 3D markers, E1-E3 over time, the newest status and metrics."""
    import foxglove.layouts as fl
    ns = namespace.rstrip('/')
    metrics = f'{ns}/swarm/metrics'

    def series(field: str, label: str) -> Any:
        return fl.PlotSeries(value=f'{metrics}.{field}', label=label, timestamp_method='receiveTime')
    plot = fl.PlotPanel(title='Cooperative capability (eqs. 15-24)', config=fl.PlotConfig(paths=[
        series('velocity_consistency', 'E1,1 velocity consistency'),
        series('position_matching', 'E1,2 position matching'),
        series('communication_equilibrium', 'E2 communication equilibrium'),
        series('safety', 'E3 safety')]))
    three_d = fl.ThreeDeePanel(title='The swarm', config=fl.ThreeDeeConfig(
        fixed_frame='world', topics={f'{ns}/swarm/markers': fl.BaseRendererRosMarkerTopicSettings(visible=True)}))
    status = fl.RawMessagesPanel(title='Latest status', config=fl.RawMessagesConfig(topic_path=f'{ns}/swarm/status'))
    table = fl.TablePanel(title='Latest metrics', config=fl.TableConfig(topic_path=metrics))
    right = fl.SplitContainer(direction='column', items=[fl.SplitItem(content=plot), fl.SplitItem(content=table),
                                                         fl.SplitItem(content=status)])
    root = fl.Layout(content=fl.SplitContainer(direction='row', items=[fl.SplitItem(content=three_d),
                                                                        fl.SplitItem(content=right)]))
    return dict(json.loads(root.to_json()))
