"""Core objects <-> uav_dmpc_msgs messages. The only place that knows both."""
import math

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Vector3
from std_msgs.msg import Header
from uav_dmpc_msgs.msg import PredictedTrajectory, SwarmMetrics

from ..core.metrics import MetricsValue
from ..core.plan import STATUS_CODES, STATUS_NAMES, Plan

FRAME_ID = 'world'


def tick_stamp(tick, dt, epoch_ns=0):
    """The header stamp of tick k: the run's epoch + k dt (deterministic, not the wall clock)."""
    ns = int(epoch_ns) + int(round(tick * dt * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def header(tick, dt, epoch_ns=0):
    return Header(stamp=tick_stamp(tick, dt, epoch_ns), frame_id=FRAME_ID)


def plan_to_msg(plan, dt, epoch_ns=0):
    msg = PredictedTrajectory()
    msg.header = header(plan.tick, dt, epoch_ns)
    msg.uav_id = int(plan.uav_id)
    msg.tick = int(plan.tick)
    msg.dt = float(dt)
    msg.positions = [Point(x=float(x[0]), y=float(x[1]), z=float(x[2])) for x in plan.states]
    msg.velocities = [Vector3(x=float(x[3]), y=float(x[4]), z=float(x[5])) for x in plan.states]
    msg.accelerations = [Vector3(x=float(u[0]), y=float(u[1]), z=float(u[2])) for u in plan.inputs]
    msg.status = STATUS_CODES[plan.status]
    msg.solver_status = plan.solver_status
    msg.solve_time = float(plan.solve_time)
    msg.cost = float(plan.cost) if math.isfinite(plan.cost) else float('nan')
    msg.iterations = int(plan.iterations)
    msg.fallback_count = int(plan.fallback_count)
    msg.late_neighbours = [int(j) for j in plan.late_neighbours]
    msg.late_count = int(plan.late_count)
    return msg


def msg_to_plan(msg):
    if len(msg.positions) != len(msg.velocities) or len(msg.accelerations) != len(msg.positions) - 1:
        raise ValueError(f'malformed PredictedTrajectory from uav {msg.uav_id}: {len(msg.positions)} positions, '
                         f'{len(msg.velocities)} velocities, {len(msg.accelerations)} accelerations')
    states = np.array([[p.x, p.y, p.z, v.x, v.y, v.z] for p, v in zip(msg.positions, msg.velocities)], dtype=float)
    inputs = np.array([[a.x, a.y, a.z] for a in msg.accelerations], dtype=float).reshape(-1, 3)
    return Plan(uav_id=msg.uav_id, tick=msg.tick, states=states, inputs=inputs,
                status=STATUS_NAMES.get(msg.status, 'unknown'), solver_status=msg.solver_status,
                solve_time=msg.solve_time, cost=msg.cost, iterations=msg.iterations,
                fallback_count=msg.fallback_count, late_neighbours=tuple(msg.late_neighbours),
                late_count=msg.late_count)


def metrics_to_msg(tick, dt, value, expected, epoch_ns=0):
    msg = SwarmMetrics()
    msg.header = header(tick, dt, epoch_ns)
    msg.tick = int(tick)
    for name in MetricsValue.FIELDS:
        setattr(msg, name, float(getattr(value, name)))
    msg.num_uavs = int(value.num_uavs)
    msg.num_uavs_expected = int(expected)
    return msg
