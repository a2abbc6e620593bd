"""python -m uav_dmpc.bringup CONFIG [--rate realtime|max] [--ticks K] [--domain-id N] [--out DIR]

Starts the leader, one agent process per tracking UAV and the metrics node, waits until
all have discovered each other (tick 0 is not started before), shows progress, and stops
after the configured run. Ctrl-C / SIGTERM stop every child within 5 s (exit 130 / 143);
a child that dies is reported by name and reason, and the others are stopped.
"""
import argparse
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import yaml

from .cli import default_run_dir, guarded
from .core.config import load_config
from .core.parameters import config_text, to_parameters
from .core.records import RunRecord
from .ros.environment import dds_environment
from .ros.shm import clean_after_exit
from .summary import format_summary

EXIT_GRACE = 10.0  # s a child that reported DONE gets to exit before it is killed (DDS shutdown hang)
STOP_GRACE = 3.0   # s between SIGINT and SIGKILL; with the shm clean-up the whole stop stays under 5 s


class Child:
    def __init__(self, name, module, params_file, params, env, log_dir):
        self.name = name
        self.log_path = log_dir / f'{name}.log'
        cmd = [sys.executable, '-m', module, '--ros-args', '-r', f'__node:={name}', '--params-file', str(params_file)]
        for key, value in params.items():
            cmd += ['-p', f'{key}:={value}']
        self.cmd = cmd
        self.log = open(self.log_path, 'wb')
        self.proc = subprocess.Popen(cmd, env=env, stdout=self.log, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, start_new_session=True)

    def poll(self):
        return self.proc.poll()

    def tail(self, lines=6):
        try:
            text = self.log_path.read_text(errors='replace').strip().splitlines()
        except OSError:
            return ''
        return '\n'.join(f'    {line}' for line in text[-lines:])


def parse_args(argv):
    ap = argparse.ArgumentParser(prog='python -m uav_dmpc.bringup', description=__doc__.split('\n\n')[1])
    ap.add_argument('config')
    ap.add_argument('--rate', choices=('realtime', 'max'), default='realtime',
                    help='realtime: one tick per dt of wall time (default); max: as fast as the slowest agent')
    ap.add_argument('--ticks', type=int, default=None, help='fly ticks 0..K (default: the config run length)')
    ap.add_argument('--lambda', dest='weight', type=float, default=None, help='obstacle weight lambda_{i,1}')
    ap.add_argument('--domain-id', type=int, default=None, help='ROS_DOMAIN_ID of the run (default: as set)')
    ap.add_argument('--out', default=None,
                    help='write trajectories.csv, metrics.csv and config.yaml here (default runs/<UTC time>)')
    ap.add_argument('--log-dir', default=None, help='children logs (default: OUT/logs or runs/<time>-bringup/logs)')
    ap.add_argument('--record', default=None, metavar='DIR',
                    help='record the run to this rosbag2 bag (default runs/<UTC time>/bag)')
    ap.add_argument('--no-record', action='store_true', help='do not record a bag')
    ap.add_argument('--startup-timeout', type=float, default=60.0, metavar='S',
                    help='give up when tick 0 has not started S seconds after launch (default 60)')
    ap.add_argument('--no-progress', action='store_true')
    ap.add_argument('--inject-delay', action='append', default=[], metavar='UAV:SECONDS',
                    help='testing: make agent UAV spend SECONDS more in every solve')
    ap.add_argument('--inject-crash', action='append', default=[], metavar='UAV:TICK',
                    help='testing: make agent UAV exit with an error at TICK')
    ap.add_argument('--inject-exit-hang', action='append', default=[], type=int, metavar='UAV',
                    help='testing: make agent UAV hang after its last tick')
    return ap.parse_args(argv)


def _pairs(items, kind, cast):
    out = {}
    for item in items:
        try:
            uav, value = item.split(':')
            out[int(uav)] = cast(value)
        except ValueError:
            raise SystemExit(f'uav_dmpc.bringup: error: {kind} takes UAV:VALUE, got {item!r}') from None
    return out


class Bringup:
    def __init__(self, ns):
        self.ns = ns
        self.cfg = load_config(ns.config).with_overrides(obstacle_weight=ns.weight, ticks=ns.ticks)
        if ns.domain_id is not None and not 0 <= ns.domain_id <= 232:
            raise SystemExit('uav_dmpc.bringup: error: --domain-id must be in 0..232')
        self.env = dds_environment(domain_id=ns.domain_id)
        run_dir = Path(default_run_dir('bringup'))
        if not ns.out:   # the CSVs, config and summary of a run go with its bag by default
            ns.out = str(run_dir)
        self.bag = None if ns.no_record else Path(ns.record) if ns.record else run_dir / 'bag'
        if self.bag is not None and self.bag.exists():
            raise SystemExit(f'uav_dmpc.bringup: error: the bag folder {self.bag} exists already')
        self.log_dir = Path(ns.log_dir) if ns.log_dir else Path(ns.out) / 'logs'
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.children = []
        self.excused = set()    # children that finished their run but did not exit cleanly
        self.stop_signal = None
        self.delays = _pairs(ns.inject_delay, '--inject-delay', float)
        self.crashes = _pairs(ns.inject_crash, '--inject-crash', int)
        for uav in (*self.delays, *self.crashes, *ns.inject_exit_hang):
            if uav not in self.cfg.ids:
                raise SystemExit(f'uav_dmpc.bringup: error: no tracking UAV {uav} in {self.cfg.source}')

    def write_config(self):
        Path(self.ns.out).mkdir(parents=True, exist_ok=True)
        (Path(self.ns.out) / 'config.yaml').write_text(config_text(self.cfg))

    def write_parameters(self):
        """The run's ROS params file: the validated configuration as every node's parameters."""
        path = self.log_dir.parent / 'params.yaml'
        text = yaml.safe_dump({'/**': {'ros__parameters': to_parameters(self.cfg)}}, sort_keys=False,
                              default_flow_style=None, width=10 ** 6)
        path.write_text(f'# ROS 2 parameters of the run of {self.cfg.source}\n{text}')
        return path

    def start(self):
        common = {'rate': self.ns.rate, 'extra_subscribers': 0 if self.bag is None else 1}
        params_file = self.write_parameters()
        self.write_config()
        spawn = lambda name, module, extra=None: self.children.append(   # noqa: E731
            Child(name, module, params_file, {**common, **(extra or {})}, self.env, self.log_dir))
        if self.bag is not None:
            spawn('recorder', 'uav_dmpc.ros.recorder_node', {'bag': str(self.bag.resolve())})
        spawn('metrics', 'uav_dmpc.ros.metrics_node',
              {'out_dir': str(Path(self.ns.out).resolve())})
        for uav in self.cfg.ids:
            extra = {'uav_id': uav}
            if uav in self.delays:
                extra['debug_solve_delay'] = self.delays[uav]
            if uav in self.crashes:
                extra['debug_crash_tick'] = self.crashes[uav]
            if uav in self.ns.inject_exit_hang:
                extra['debug_hang_on_exit'] = 'true'
            spawn(f'uav{uav}', 'uav_dmpc.ros.agent_node', extra)
        spawn('leader', 'uav_dmpc.ros.leader_node',
              {'expected_nodes': '[metrics, recorder]' if self.bag is not None else '[metrics]'})

    def on_signal(self, signum, _frame):
        self.stop_signal = signum

    def stop_all(self):
        """SIGINT every live child, SIGKILL what is left after STOP_GRACE; returns the names killed."""
        for c in self.children:
            if c.poll() is None:
                try:
                    os.killpg(c.proc.pid, signal.SIGINT)
                except ProcessLookupError:
                    pass
        end = time.monotonic() + STOP_GRACE
        while time.monotonic() < end and any(c.poll() is None for c in self.children):
            time.sleep(0.05)
        killed = []
        for c in self.children:
            if c.poll() is None:
                try:
                    os.killpg(c.proc.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                c.proc.wait()
                killed.append(c)
        for c in self.children:
            c.log.close()
        return [c.name for c in killed]


class Progress:
    def __init__(self, ticks, enabled):
        self.ticks = ticks
        self.enabled = enabled
        self.tty = sys.stdout.isatty()
        self.last_print = -1

    def show(self, msg):
        if not self.enabled:
            return
        k = msg.tick
        text = (f'tick {k}/{self.ticks}  E1,1 {msg.velocity_consistency:.3f}  E1,2 {msg.position_matching:.3f}  '
                f'E2 {msg.communication_equilibrium:.3f}  E3 {msg.safety:.3f}')
        if self.tty:
            done = int(30 * (k + 1) / (self.ticks + 1))
            print(f'\r[{"#" * done}{"." * (30 - done)}] {text}', end='', flush=True)
        elif k == self.ticks or k - self.last_print >= max(1, self.ticks // 10):
            print(text, flush=True)
            self.last_print = k

    def end(self):
        if self.enabled and self.tty:
            print()


def supervise(b):
    """Run until every child exits, one dies, or a signal arrives; returns the exit code."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions
    from uav_dmpc_msgs.msg import AgentStatus, SwarmMetrics

    from .ros import topics
    from .ros.qos import STATUS_QOS, TICK_QOS
    from .ros.swarm_node import shutdown_rclpy

    os.environ.update(b.env)
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('bringup')
    progress = Progress(b.cfg.ticks, not b.ns.no_progress)
    timing = {'start': time.monotonic()}

    ready = set()
    done = {}      # node name -> when it reported DONE

    def on_status(msg):
        if msg.state == AgentStatus.STATE_DONE:
            done.setdefault(msg.node_name, time.monotonic())
        if msg.state in (AgentStatus.STATE_READY, AgentStatus.STATE_RUNNING, AgentStatus.STATE_DONE):
            ready.add(msg.node_name)
        if msg.node_name == 'leader' and msg.state == AgentStatus.STATE_RUNNING and 'tick0' not in timing:
            timing['tick0'] = time.monotonic()
        if msg.node_name == 'leader' and msg.state == AgentStatus.STATE_DONE:
            timing['leader'] = msg.message
    node.create_subscription(AgentStatus, topics.STATUS, on_status, STATUS_QOS)
    node.create_subscription(SwarmMetrics, topics.METRICS, progress.show, TICK_QOS)
    b.start()
    code = 0
    try:
        while True:
            rclpy.spin_once(node, timeout_sec=0.05)
            if b.stop_signal is not None:
                progress.end()
                name = signal.Signals(b.stop_signal).name
                print(f'uav_dmpc.bringup: {name}: stopping {len(b.children)} processes', file=sys.stderr)
                code = 128 + b.stop_signal
                break
            for c in b.children:   # finished its run, then stuck or watchdog-exited in DDS shutdown
                late = c.name in done and c.poll() is None and time.monotonic() - done[c.name] > EXIT_GRACE
                if late or (c.name in done and c.poll() not in (None, 0) and c.name not in b.excused):
                    if late:
                        os.killpg(c.proc.pid, signal.SIGKILL)
                        c.proc.wait()
                    b.excused.add(c.name)
                    print(f'uav_dmpc.bringup: {c.name} finished its run but hung in DDS shutdown '
                          f'({"killed" if late else f"exit code {c.poll()}"}); its results are complete',
                          file=sys.stderr)
            dead = [c for c in b.children if c.poll() not in (None, 0) and c.name not in b.excused]
            if dead:
                progress.end()
                for c in dead:
                    print(f'uav_dmpc.bringup: {c.name} (pid {c.proc.pid}) died with exit code {c.poll()}; '
                          f'log {c.log_path}:\n{c.tail()}', file=sys.stderr)
                print('uav_dmpc.bringup: stopping the others', file=sys.stderr)
                code = 1
                break
            if all(c.poll() == 0 or (c.name in b.excused and c.poll() is not None) for c in b.children):
                break
            if 'tick0' not in timing and time.monotonic() - timing['start'] > b.ns.startup_timeout:
                progress.end()
                waiting = sorted(c.name for c in b.children if c.name != 'leader' and c.name not in ready)
                print(f'uav_dmpc.bringup: tick 0 did not start within {b.ns.startup_timeout:g} s; not READY '
                      f'(publishers and subscriptions unmatched): {", ".join(waiting) or "none; the leader"}; '
                      f'logs in {b.log_dir}', file=sys.stderr)
                code = 1
                break
    finally:
        timing['end'] = time.monotonic()
        killed = b.stop_all()
        shutdown_rclpy(node)
        # a killed child, and now and then two participants closing at once, leave Fast DDS files behind
        clean_after_exit()
    if killed:
        print(f'uav_dmpc.bringup: killed after {STOP_GRACE:g} s: {", ".join(killed)}', file=sys.stderr)
    progress.end()
    return code, timing


@guarded('uav_dmpc.bringup')
def main(args=None):
    ns = parse_args(sys.argv[1:] if args is None else args)
    b = Bringup(ns)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, b.on_signal)
    print(f'uav_dmpc.bringup: {len(b.cfg.uavs) + 2 + (b.bag is not None)} processes, ticks 0..{b.cfg.ticks}, rate {ns.rate}, '
          f'ROS_DOMAIN_ID={b.env.get("ROS_DOMAIN_ID", "0 (default)")}, logs in {b.log_dir}', flush=True)
    code, timing = supervise(b)
    if code == 0:
        startup = timing.get('tick0', timing['end']) - timing['start']
        print(f'start-up (processes + discovery) {startup:.2f} s, ticks {timing["end"] - timing.get("tick0", timing["end"]):.2f} s '
              f'with shut-down ({timing.get("leader", "leader reported no tick span")})')
        print(format_summary(b.cfg, RunRecord.read(ns.out, b.cfg.dt), 'distributed run'))
        print(f'  wrote {ns.out}/trajectories.csv, {ns.out}/metrics.csv, {ns.out}/config.yaml')
    if b.bag is not None and (b.bag / 'metadata.yaml').exists():
        print(f'  bag: {b.bag}')
    return code


if __name__ == '__main__':
    sys.exit(main())
