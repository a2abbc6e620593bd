"""uav_dmpc: distributed MPC formation control of a UAV swarm (Drones 2025, 9, 366).

``uav_dmpc.core`` is the pure core (no ROS): model, graph, local MPC controller,
metrics, configuration and the in-process simulator. ``uav_dmpc.ros`` holds the thin
rclpy nodes around it; the command-line tools sit at the package top level.
"""
__version__ = '0.1.0'


def exit_on_stop_while_importing(tool: str) -> None:
    """Until the tool's ``main()`` takes its signals over: Ctrl-C / SIGTERM end it with 130 / 143 and one line.

    A tool's modules take one or two seconds to import on a slow day (rclpy, CasADi); a stop in that
    time was a KeyboardInterrupt traceback of whatever was importing, or (SIGTERM) a silent death.
    """
    import signal
    import sys
    from types import FrameType

    def stopped(signum: int, _frame: FrameType | None) -> None:
        print(f'python -m uav_dmpc.{tool}: stopped by {signal.Signals(signum).name}', file=sys.stderr)
        sys.exit(128 + signum)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, stopped)
