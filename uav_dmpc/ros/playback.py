"""Republishing a recorded run, so any subscriber sees it again.

Each message goes out as its recorded CDR bytes (nothing re-encoded), with its recorded
timing, on the interface's QoS.
"""
from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import rclpy
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.publisher import Publisher

from . import interface

Message = tuple[str, str, int, bytes]   # topic, type, timestamp_ns, serialized bytes


def publishers(node: Node, messages: Sequence[Message]) -> dict[str, Publisher]:
    """One publisher per recorded topic, with the run's QoS (latched /swarm/config and /swarm/status)."""
    pubs: dict[str, Publisher] = {}
    for topic, msgtype, _, _ in messages:
        if topic not in pubs:
            pubs[topic] = node.create_publisher(interface.message_class(msgtype), topic,
                                                interface.qos_of(topic).profile())
    return pubs


def wait_for_subscribers(node: Node, pubs: dict[str, Publisher], timeout: float) -> None:
    """Up to ``timeout`` s until every topic has a subscriber (or go on without them)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end and not all(p.get_subscription_count() for p in pubs.values()):
        rclpy.spin_once(node, timeout_sec=0.02)


def play(pubs: dict[str, Publisher], messages: Sequence[Message], rate: float,
         also: Callable[[str, str, bytes], None] | None = None) -> int:
    """Publish ``messages`` once at ``rate`` times the recorded speed; returns the count published.

    ``also(topic, type, bytes)`` is called with each message as it goes out (the Foxglove relay).
    """
    first = messages[0][2]
    start = time.monotonic()
    for topic, msgtype, stamp, raw in messages:
        due = start + (stamp - first) / 1e9 / rate
        while (delay := due - time.monotonic()) > 0:
            time.sleep(min(delay, 0.05))
        pubs[topic].publish(bytes(raw))
        if also is not None:
            also(topic, msgtype, raw)
    return len(messages)


def flush(pubs: dict[str, Publisher], timeout: float = 3.0) -> None:
    """Wait until the reliable subscribers acknowledged everything published."""
    for p in pubs.values():
        p.wait_for_all_acked(Duration(seconds=timeout))
