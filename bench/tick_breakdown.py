"""Where the time of a --rate max tick goes (issue 11, item 5), by executor and agents per process.

Runs of config/paper.yaml (10 UAVs) at --rate max, no bag, with rclpy's SingleThreadedExecutor
(UAV_DMPC_EXECUTOR=single) or its EventsExecutor (the default), one agent per process or
several, and 5 per process with the metrics, world and leader in one process (--compose-nodes).
For each: the wall time per tick and the start-up, from bringup's report; the CPU per tick of
each kind of process, as the difference between a run of T and of 3T ticks (so the
start-up's imports and solver builds drop out), sampled from /proc; inside the agents' CPU, the
solves (their solve_time) and the message conversions (each plan, odometry and command
encoded and decoded as often as a tick does, timed here in-process), the rest being the
executor, rclpy and DDS. Also the transport: one hop of a plan between two processes (half a
round trip, measured here). Baseline: the in-process simulator on the same ticks, same machine.
Inside one solve (LocalMPC.solve, simulator, same ticks): the CasADi solver calls (C work and the
numpy <-> DM conversion of their arguments and results) against the Python around them (the
parameters, the slack start, stats(), the feasibility check, the slacks).

    python bench/tick_breakdown.py [--ticks 100] [--solve-split]   # --solve-split: that split alone
"""
import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from proc_tree import watch  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402

from uav_dmpc.cli.common import Progress  # noqa: E402
from uav_dmpc.core.config import load_config  # noqa: E402
from uav_dmpc.core.simulator import Simulator  # noqa: E402
from uav_dmpc.ros.cdr import read_accel_stamped, read_odometry, read_trajectory  # noqa: E402
from uav_dmpc.ros.conversions import (  # noqa: E402
    command_to_cdr,
    command_to_msg,
    msg_to_command,
    msg_to_plan,
    odometry_to_state,
    plan_to_cdr,
    plan_to_msg,
    state_to_odometry,
    state_to_odometry_cdr,
    tick_stamp,
)
from uav_dmpc.storage.records import read_csv, read_timing  # noqa: E402

ECHO = '''
import sys, rclpy
from uav_dmpc_msgs.msg import PredictedTrajectory
from uav_dmpc.ros.interface import TICK_QOS
rclpy.init()
node = rclpy.create_node('echo')
pub = node.create_publisher(PredictedTrajectory, '/bench/pong', TICK_QOS.profile())
node.create_subscription(PredictedTrajectory, '/bench/ping', pub.publish, TICK_QOS.profile())
print('READY', flush=True)
rclpy.spin(node)
'''


def per_call(fn, n=2000):
    start = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - start) / n


def conversion_costs(plan):
    """Seconds per encode + serialize, per deserialize + decode, of a plan, an odometry, a command."""
    msg_type = type(plan_to_msg(plan, 0.2))
    raw = serialize_message(plan_to_msg(plan, 0.2))
    odom = state_to_odometry(1, plan.states[0], tick_stamp(3, 0.2))
    odom_raw, odom_type = serialize_message(odom), type(odom)
    cmd = command_to_msg(plan.inputs[0], tick_stamp(3, 0.2))
    cmd_raw, cmd_type = serialize_message(cmd), type(cmd)
    # as the nodes do (plans and odometry written and read as bytes), and rclpy's way
    return {
        'plan out': per_call(lambda: plan_to_cdr(plan, 0.2)),
        'plan out (rclpy)': per_call(lambda: serialize_message(plan_to_msg(plan, 0.2))),
        'plan in': per_call(lambda: msg_to_plan(read_trajectory(raw, len(raw)))),
        'plan in (rclpy)': per_call(lambda: msg_to_plan(deserialize_message(raw, msg_type))),
        'odometry out': per_call(lambda: state_to_odometry_cdr(1, plan.states[0], tick_stamp(3, 0.2))),
        'odometry out (rclpy)': per_call(lambda: serialize_message(state_to_odometry(1, plan.states[0],
                                                                                     tick_stamp(3, 0.2)))),
        'odometry in': per_call(lambda: odometry_to_state(read_odometry(odom_raw))),
        'odometry in (rclpy)': per_call(lambda: odometry_to_state(deserialize_message(odom_raw, odom_type))),
        'command out': per_call(lambda: command_to_cdr(plan.inputs[0], tick_stamp(3, 0.2))),
        'command out (rclpy)': per_call(lambda: serialize_message(command_to_msg(plan.inputs[0], tick_stamp(3, 0.2)))),
        'command in': per_call(lambda: msg_to_command(read_accel_stamped(cmd_raw))),
        'command in (rclpy)': per_call(lambda: msg_to_command(deserialize_message(cmd_raw, cmd_type))),
    }


def marker_costs(cfg, plans):
    """Seconds per tick for the metrics node's MarkerArray: rclpy's message serialized, its bytes written directly."""
    from std_msgs.msg import Header

    from uav_dmpc.ros.markers import swarm_markers, swarm_markers_cdr
    scene = cfg.scene()
    args = (Header(frame_id='world'), plans, scene.obstacle_positions(0)[:, 0], cfg.safety)
    return {'markers out (rclpy)': per_call(lambda: serialize_message(swarm_markers(*args, radii=scene.radii)), 200),
            'markers out (written, as published)': per_call(lambda: swarm_markers_cdr(*args, radii=scene.radii), 200)}


def agent_conversions_per_tick(cfg, cost):
    """CPU s per tick the agents spend converting messages.

    Each publishes a plan and a command, and takes the leader's plan, its neighbours' plans and its odometry.
    """
    m, edges = len(cfg.uavs), len(cfg.graph.edges)
    return (m * (cost['plan out'] + cost['command out'] + cost['odometry in'] + cost['plan in'])
            + 2 * edges * cost['plan in'])


def one_hop(plan, domain, rounds=300):
    """Seconds: half the median round trip of a plan to another process and back."""
    import rclpy

    from uav_dmpc.ros.interface import TICK_QOS
    from uav_dmpc_msgs.msg import PredictedTrajectory
    env = {**os.environ, 'ROS_DOMAIN_ID': str(domain)}
    echo = subprocess.Popen([sys.executable, '-c', ECHO], env=env, stdout=subprocess.PIPE, text=True, cwd=REPO)
    os.environ['ROS_DOMAIN_ID'] = str(domain)
    rclpy.init()
    node = rclpy.create_node('ping')
    got = []
    pub = node.create_publisher(PredictedTrajectory, '/bench/ping', TICK_QOS.profile())
    node.create_subscription(PredictedTrajectory, '/bench/pong', lambda m: got.append(time.perf_counter()),
                             TICK_QOS.profile())
    try:
        echo.stdout.readline()
        while pub.get_subscription_count() < 1 or node.count_publishers('/bench/pong') < 1:
            rclpy.spin_once(node, timeout_sec=0.05)
        time.sleep(0.5)
        msg, trips = plan_to_msg(plan, 0.2), []
        for _ in range(rounds):
            got.clear()
            sent = time.perf_counter()
            pub.publish(msg)
            while not got:
                rclpy.spin_once(node, timeout_sec=1.0)
            trips.append(got[0] - sent)
        return statistics.median(trips) / 2
    finally:
        echo.kill()
        echo.wait()
        node.destroy_node()
        rclpy.shutdown()


def run(ticks, executor, per_process, domain, compose=False):
    out = Path(tempfile.mkdtemp(prefix=f'bench-tick-{executor}-'))
    cmd = [sys.executable, '-m', 'uav_dmpc.bringup', str(REPO / 'config' / 'paper.yaml'), '--rate', 'max',
           '--ticks', str(ticks), '--out', str(out), '--no-progress', '--no-record', '--domain-id', str(domain),
           '--agents-per-process', str(per_process), *(['--compose-nodes'] if compose else [])]
    env = {**os.environ, 'UAV_DMPC_EXECUTOR': executor}
    code, stdout, stderr, peaks, _ = watch(cmd, REPO, env, interval=0.05)
    if code != 0:
        raise SystemExit(f'bringup failed ({code}):\n{stderr[-3000:]}')
    cpu = defaultdict(float)
    for name, seconds in peaks.by_name(peaks.cpu).items():
        cpu['agents' if name.startswith(('uav', 'agents')) else name] += seconds
    solves = sum(r['solve_time'] for r in read_csv(out / 'trajectories.csv') if r['uav'])
    timing = read_timing(out)
    return {'startup': timing.startup_s, 'ticking': timing.span_s, 'cpu': cpu, 'solves': solves,
            'processes': timing.processes}


def solve_split(ticks):
    """Medians over a simulator run, s per solve: the whole LocalMPC.solve, its CasADi solver calls, the rest."""
    from uav_dmpc.core.controller import LocalMPC
    calls, solves = [], []
    call, solve = LocalMPC._call, LocalMPC.solve

    def timed_call(self, solver, w0, p):
        # a continued SQP (LocalMPC._continue) calls again with the solver already wrapped
        return call(self, solver if isinstance(solver, _Timed) else _Timed(solver, calls), w0, p)

    def timed_solve(self, *args, **kwargs):
        calls.append(0.0)
        t = time.perf_counter()
        sol = solve(self, *args, **kwargs)
        solves.append(time.perf_counter() - t)
        return sol
    LocalMPC._call, LocalMPC.solve = timed_call, timed_solve
    try:
        Simulator(load_config(REPO / 'config' / 'paper.yaml').with_overrides(ticks=ticks)).run()
    finally:
        LocalMPC._call, LocalMPC.solve = call, solve
    return (statistics.median(solves), statistics.median(calls),
            statistics.median(s - c for s, c in zip(solves, calls, strict=True)))


class _Timed:
    """A solver whose calls add their time to ``calls[-1]``; the rest of it (res, kind, stats) read through."""

    def __init__(self, solver, calls):
        self.solver, self.calls = solver, calls

    def __call__(self, *args):
        t = time.perf_counter()
        try:
            return self.solver(*args)      # core.controller.InPlaceFunction: the bounds are set in it once
        finally:
            self.calls[-1] += time.perf_counter() - t

    def __getattr__(self, name):
        return getattr(self.solver, name)


def print_solve_split(ticks):
    whole, casadi, rest = solve_split(ticks)
    print(f'one solve (medians over {ticks + 1} ticks x 10 UAVs, simulator): {whole * 1e3:.3f} ms; its CasADi '
          f'solver calls {casadi * 1e3:.3f} ms ({casadi / whole:.0%}), the Python around them {rest * 1e3:.3f} ms')


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--ticks', type=int, default=100)
    ap.add_argument('--domain-id', type=int, default=92)
    ap.add_argument('--solve-split', action='store_true', help='print the split of one solve alone')
    ns = ap.parse_args()
    print_solve_split(ns.ticks)
    if ns.solve_split:
        return
    t = ns.ticks
    cfg = load_config(REPO / 'config' / 'paper.yaml').with_overrides(ticks=3 * t)
    sim = Simulator(cfg)
    result = sim.run()
    sim_tick = sim.wall_time / (3 * t + 1)
    solves = [p.solve_time for plans in result.plans.values() for i, p in plans.items() if i]
    cost = conversion_costs(result.plans[10][1])
    conv = agent_conversions_per_tick(cfg, cost)
    hop = one_hop(result.plans[10][1], ns.domain_id)
    print(f'baseline, the in-process simulator: {sim_tick * 1e3:.2f} ms per tick, of which solves '
          f'{sum(solves) / (3 * t + 1) * 1e3:.2f} ms (10 UAVs; per solve: median {statistics.median(solves) * 1e3:.3f} '
          f'ms)')
    print('conversion, per message (encode + serialize / deserialize + decode): ' +
          ', '.join(f'{k} {v * 1e6:.0f} us' for k, v in cost.items()) +
          f'; the agents convert {conv * 1e3:.2f} ms per tick in all')
    markers = marker_costs(cfg, result.plans[10])
    (typed, a), (written, b) = markers.items()
    print(f'the metrics node\'s markers of a tick: {typed} {a * 1e6:.0f} us, {written} {b * 1e6:.0f} us '
          f'({a / b:.1f}x less)')
    print(f'transport: one hop of a plan between two processes {hop * 1e3:.3f} ms (half the median round trip)')
    progress = Progress()
    for executor, per_process, compose in (('single', 1, False), ('events', 1, False), ('events', 5, False),
                                           ('events', 10, False), ('events', 5, True)):
        what = f'executor {executor}, {per_process} agent(s) per process{", --compose-nodes" if compose else ""}'
        progress.update(f'{what}: {t} and {3 * t} ticks ...')
        short, long = (run(t, executor, per_process, ns.domain_id, compose),
                       run(3 * t, executor, per_process, ns.domain_id, compose))
        progress.end()
        per_tick = long['ticking'] / (3 * t)
        cpu = {k: (long['cpu'][k] - short['cpu'].get(k, 0.0)) / (2 * t) for k in long['cpu']}
        solve = (long['solves'] - short['solves']) / (2 * t)
        print(f'\n{what} ({long["processes"]} processes): '
              f'{per_tick * 1e3:.1f} ms per tick, {per_tick / sim_tick:.1f}x the simulator; start-up '
              f'{long["startup"]:.2f} s')
        print(f'  CPU per tick {sum(cpu.values()) * 1e3:.1f} ms on 2 cores: ' +
              ', '.join(f'{k} {v * 1e3:.1f} ms' for k, v in sorted(cpu.items())))
        print(f'  agents {cpu["agents"] * 1e3:.1f} ms = solves {solve * 1e3:.1f} ms + conversions {conv * 1e3:.1f} ms'
              f' + executor, rclpy and DDS {(cpu["agents"] - solve - conv) * 1e3:.1f} ms')


if __name__ == '__main__':
    main()
