"""Where the time of a --rate max tick goes (issue 11, item 5), with either executor.

A 150-tick --rate max bringup of config/paper.yaml (10 UAVs, 14 processes) per executor
(UAV_DMPC_EXECUTOR=single: rclpy's SingleThreadedExecutor; events: its EventsExecutor, the
default). Measured and printed:
- wall time per tick, split from the bag's receive times: leader tick k -> the last odometry
  of tick k (the world), -> the last agent plan of tick k (the agents), -> leader tick k+1
  (the barrier);
- CPU per tick of each kind of process (from /proc), and inside the agents' CPU: the solves
  (their solve_time) and the message conversions (each plan, odometry and command encoded and
  decoded as often as the run does, timed here in-process); the rest is the executor, rclpy
  and DDS;
- the baseline: the in-process simulator on the same ticks (same machine, same moment).

    python bench/tick_breakdown.py [--ticks 150]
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

import numpy as np  # noqa: E402
from proc_tree import Peaks  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402

from uav_dmpc.core.config import load_config  # noqa: E402
from uav_dmpc.core.simulator import Simulator  # noqa: E402
from uav_dmpc.ros.conversions import (  # noqa: E402
    command_to_msg,
    msg_to_command,
    msg_to_plan,
    odometry_to_state,
    plan_to_msg,
    state_to_odometry,
    tick_stamp,
)
from uav_dmpc.storage.bag import deserialize, read_bag  # noqa: E402


def per_call(fn, n=2000):
    start = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - start) / n


def conversion_costs(plan):
    """S per encode + serialize, per deserialize + decode, of a plan, an odometry, a command."""
    msg_type = type(plan_to_msg(plan, 0.2))
    raw = serialize_message(plan_to_msg(plan, 0.2))
    odom = state_to_odometry(1, plan.states[0], tick_stamp(3, 0.2))
    odom_raw, odom_type = serialize_message(odom), type(odom)
    cmd = command_to_msg(plan.inputs[0], tick_stamp(3, 0.2))
    cmd_raw, cmd_type = serialize_message(cmd), type(cmd)
    return {
        'plan out': per_call(lambda: serialize_message(plan_to_msg(plan, 0.2))),
        'plan in': per_call(lambda: msg_to_plan(deserialize_message(raw, msg_type))),
        'odometry out': per_call(lambda: serialize_message(state_to_odometry(1, plan.states[0], tick_stamp(3, 0.2)))),
        'odometry in': per_call(lambda: odometry_to_state(deserialize_message(odom_raw, odom_type))),
        'command out': per_call(lambda: serialize_message(command_to_msg(plan.inputs[0], tick_stamp(3, 0.2)))),
        'command in': per_call(lambda: msg_to_command(deserialize_message(cmd_raw, cmd_type))),
    }


def agent_conversions_per_tick(cfg, cost):
    """CPU s per tick the agents spend converting messages.

    Each publishes a plan and a command, and takes the leader's plan, its neighbours' plans and its odometry.
    """
    edges = len(cfg.graph.edges)
    m = len(cfg.uavs)
    return (m * (cost['plan out'] + cost['command out'] + cost['odometry in'] + cost['plan in'])
            + 2 * edges * cost['plan in'])


def run(ticks, executor, domain):
    out = Path(tempfile.mkdtemp(prefix=f'bench-tick-{executor}-'))
    cmd = [sys.executable, '-m', 'uav_dmpc.bringup', str(REPO / 'config' / 'paper.yaml'), '--rate', 'max',
           '--ticks', str(ticks), '--out', str(out), '--no-progress', '--domain-id', str(domain)]
    env = {**os.environ, 'UAV_DMPC_EXECUTOR': executor}
    proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    peaks = Peaks()
    while proc.poll() is None:
        peaks.update(proc.pid)
        time.sleep(0.1)
    stdout, stderr = proc.communicate()
    if proc.returncode != 0:
        raise SystemExit(f'bringup failed ({proc.returncode}):\n{stderr[-3000:]}')
    return out, peaks, stdout


def segments(bag):
    """Per tick k: (leader k, last odometry k, last agent plan k) receive times, s; solve times by tick."""
    leader, odom, plans, solves = {}, defaultdict(float), defaultdict(float), defaultdict(list)
    for topic, msgtype, t_ns, raw in read_bag(bag):
        t = t_ns / 1e9
        if topic.endswith('/predicted_trajectory'):
            msg = deserialize(raw, msgtype)
            if msg.uav_id == 0:
                leader.setdefault(msg.tick, t)
            else:
                plans[msg.tick] = max(plans[msg.tick], t)
                solves[msg.tick].append(msg.solve_time)
        elif topic.endswith('/odom'):
            msg = deserialize(raw, msgtype)
            odom[(msg.header.stamp.sec, msg.header.stamp.nanosec)] = max(
                odom[(msg.header.stamp.sec, msg.header.stamp.nanosec)], t)
    stamps = sorted(odom)
    odom_by_tick = {k: odom[s] for k, s in enumerate(stamps)}   # one stamp per tick, in order
    rows = []
    for k in sorted(leader):
        if k + 1 in leader and k in plans and k in odom_by_tick:
            ready = max(leader[k], odom_by_tick[k])
            rows.append((leader[k + 1] - leader[k], ready - leader[k], plans[k] - ready, leader[k + 1] - plans[k],
                         max(solves[k]), sum(solves[k])))
    return rows


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--ticks', type=int, default=150)
    ap.add_argument('--domain-id', type=int, default=92)
    ns = ap.parse_args()
    cfg = load_config(REPO / 'config' / 'paper.yaml').with_overrides(ticks=ns.ticks)
    sim = Simulator(cfg)
    result = sim.run()
    sim_tick = sim.wall_time / (ns.ticks + 1)
    sim_solve = sum(p.solve_time for plans in result.plans.values() for i, p in plans.items() if i) / (ns.ticks + 1)
    cost = conversion_costs(result.plans[10][1])
    conv = agent_conversions_per_tick(cfg, cost)
    print(f'baseline, the in-process simulator: {sim_tick * 1e3:.2f} ms per tick, of which solves '
          f'{sim_solve * 1e3:.2f} ms (10 UAVs, {ns.ticks} ticks)')
    print('conversion, per message (encode + serialize / deserialize + decode): ' +
          ', '.join(f'{k} {v * 1e6:.0f} us' for k, v in cost.items()))
    for executor in ('single', 'events'):
        out, peaks, stdout = run(ns.ticks, executor, ns.domain_id)
        rows = segments(out / 'bag')
        med = [statistics.median(col) for col in zip(*rows, strict=True)]
        startup = float(stdout.split('start-up (processes + discovery) ')[1].split(' s')[0])
        cpu = defaultdict(float)
        for name, seconds in peaks.by_name(peaks.cpu).items():
            cpu['agents' if name.startswith('uav') else name] += seconds
        ticks = ns.ticks + 1
        agents = cpu['agents'] / ticks
        solves = float(np.mean([r[5] for r in rows]))
        print(f'\nexecutor {executor}: {med[0] * 1e3:.1f} ms per tick (median), {med[0] / sim_tick:.1f}x the '
              f'simulator; start-up {startup:.2f} s')
        print(f'  wall, median per tick: leader tick -> last odometry {med[1] * 1e3:.1f} ms, -> last agent plan '
              f'{med[2] * 1e3:.1f} ms (slowest solve {med[4] * 1e3:.2f} ms), -> next leader tick '
              f'{med[3] * 1e3:.1f} ms')
        print('  CPU per tick (whole process lifetimes, start-up included): ' +
              ', '.join(f'{k} {v / ticks * 1e3:.1f} ms' for k, v in sorted(cpu.items())))
        print(f'  agents\' CPU per tick {agents * 1e3:.1f} ms = solves {solves * 1e3:.1f} ms + conversions '
              f'{conv * 1e3:.1f} ms + executor, rclpy, DDS and start-up {(agents - solves - conv) * 1e3:.1f} ms')


if __name__ == '__main__':
    main()
