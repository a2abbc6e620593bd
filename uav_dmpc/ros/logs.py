"""A node's log lines as rclpy writes them, without rclpy's search for the line that called it.

rclpy's logger looks for its caller with ``inspect.getframeinfo`` on every call, throttled or
not, and that reads the caller's source file: ~0.2-0.45 ms a call here, about a solve. A
node that fell behind says so on every tick of every agent (ticks flown on the previous plan,
late plans), so a 100-UAV run that fell behind in real time spent a fifth of its agents' CPU on
those lines and fell further behind. ``NodeLog`` writes the same line through the same rcutils
call (the same output, /rosout included), with the caller read from the frame itself, and
throttles before any of it: ~5 µs a line, ~1.4 µs one held back (``python bench/log_cost.py``).
"""
from __future__ import annotations

import sys
import time

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.impl.rcutils_logger import RcutilsLogger
from rclpy.logging import LoggingSeverity


class NodeLog:
    """info / warning / error of a node's logger; ``every`` (s): at most one line a period from that call site."""

    def __init__(self, logger: RcutilsLogger) -> None:
        self.logger = logger
        self._last: dict[tuple[str, int], float] = {}   # call site -> when it last wrote (time.monotonic)

    def info(self, text: str, every: float = 0.0) -> None:
        self._write(LoggingSeverity.INFO, text, every)

    def warning(self, text: str, every: float = 0.0) -> None:
        self._write(LoggingSeverity.WARN, text, every)

    def error(self, text: str, every: float = 0.0) -> None:
        self._write(LoggingSeverity.ERROR, text, every)

    def _write(self, severity: LoggingSeverity, text: str, every: float) -> None:
        if not self.logger.is_enabled_for(severity):
            return
        caller = sys._getframe(2)   # the node's line that called info / warning / error
        code = caller.f_code
        if every > 0.0:
            site, now = (code.co_filename, caller.f_lineno), time.monotonic()
            if now - self._last.get(site, -every) < every:
                return
            self._last[site] = now
        _rclpy.rclpy_logging_rcutils_log(severity, self.logger.name, text, code.co_name, code.co_filename,
                                         caller.f_lineno)
