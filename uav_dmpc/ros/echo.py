"""`ros2 topic echo` and `ros2 topic list` for machines without ros2cli, on one rclpy node."""
from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import Any, TextIO

import rclpy
from rclpy.node import Node

from ..core.errors import RunFailed
from . import interface
from .introspection import message_to_dict, message_to_yaml, pick, to_yaml


def list_topics(node: Node, out: TextIO = sys.stdout, settle: float = 0.5) -> None:
    """Print every topic of the graph with its types, after ``settle`` seconds of discovery."""
    end = time.monotonic() + settle
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    for name, types in sorted(node.get_topic_names_and_types()):
        out.write(f'{name} [{", ".join(types)}]\n')


def wait_for_type(node: Node, topic: str, timeout: float | None) -> str:
    """The message type of ``topic`` once a publisher of it is discovered; RunFailed after ``timeout`` s."""
    start = time.monotonic()
    while True:
        types = dict(node.get_topic_names_and_types()).get(topic, [])
        if types:
            return str(types[0])
        if timeout is not None and time.monotonic() - start > timeout:
            raise RunFailed(f'no publisher of {topic} within {timeout:g} s')
        rclpy.spin_once(node, timeout_sec=0.1)


def formatter(type_name: str, field: str | None) -> Callable[[Any], str]:
    """Message -> the text echo prints for it: the whole message, or one field."""
    if field is None:
        return message_to_yaml
    return lambda msg: to_yaml(pick(message_to_dict(msg), field, type_name))


def echo(node: Node, topic: str, *, once: bool = False, field: str | None = None, timeout: float | None = None,
         out: TextIO = sys.stdout) -> None:
    """Print the messages of ``topic`` as YAML, '---' after each, until Ctrl-C (or one, with ``once``).

    ``timeout``: give up (RunFailed) after that many seconds without a publisher or a message.
    """
    type_name = wait_for_type(node, topic, timeout)
    text_of = formatter(type_name, field)
    printed: list[str] = []
    errors: list[Exception] = []

    def on_msg(msg: Any) -> None:
        try:
            printed.append(text_of(msg))
        except Exception as exc:   # noqa: BLE001 - raised again outside the executor's callback
            errors.append(exc)
            return
        out.write(printed[-1] + '---\n')
        out.flush()

    node.create_subscription(interface.message_class(type_name), topic, on_msg,
                             interface.qos_of(topic).profile())
    last, seen = time.monotonic(), 0
    while not errors and not (once and printed):
        rclpy.spin_once(node, timeout_sec=0.1)
        if len(printed) > seen:
            last, seen = time.monotonic(), len(printed)
        elif timeout is not None and time.monotonic() - last > timeout:
            raise RunFailed(f'no message on {topic} within {timeout:g} s')
    if errors:
        raise errors[0]
