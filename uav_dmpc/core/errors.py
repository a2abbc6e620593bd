"""Every exception of uav_dmpc that a user can cause and fix, and the exit code each maps to.

The command-line tools (``uav_dmpc.cli.common.tool``) and the nodes (``ros.swarm_node.run_node``)
print one of these as a single ``prog: error: ...`` line and exit with its ``exit_code``:

- 0: success
- 1: the run failed (:class:`RunFailed`)
- 2: bad input: configuration, arguments, paths, bags (:class:`ConfigError`, :class:`InputError`)
- 3: the run completed, degraded: UAVs were lost on the way (bringup)
- 128 + N: stopped by signal N (130 for Ctrl-C, 143 for SIGTERM)
"""
from __future__ import annotations

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_BAD_INPUT = 2
EXIT_DEGRADED = 3
EXIT_SIGNAL_BASE = 128


class UavDmpcError(Exception):
    """The base of the package's errors: a message meant for the user, and an exit code."""

    exit_code = EXIT_BAD_INPUT


class InputError(UavDmpcError):
    """A command-line argument or a path is wrong (missing, not writable, not what it should be)."""


class ConfigError(InputError, ValueError):
    """A configuration file or parameter is wrong; the message names the file and the key."""

    def __init__(self, source: object, key: str | None, message: str) -> None:
        self.source = str(source)
        self.key = key
        self.message = message
        where = f'{self.source}: {key}' if key else self.source
        super().__init__(f'{where}: {message}')


class BagError(InputError):
    """A path is not a readable rosbag2 bag of a uav_dmpc run, or a bag cannot be written there."""


class MessageError(InputError, ValueError):
    """A message does not decode into a core object (wrong array lengths)."""


class RunFailed(UavDmpcError):
    """The run itself failed: a process died, start-up timed out, results disagree."""

    exit_code = EXIT_FAILED
