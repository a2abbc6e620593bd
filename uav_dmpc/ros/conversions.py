"""Core objects <-> uav_dmpc_msgs messages: the only place that knows both.

The decoders read fields by name only, so they serve the rclpy messages of the nodes and
the messages a bag reader deserializes (rosbags' classes have the same fields) alike.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import AccelStamped, Point, Vector3
from nav_msgs.msg import Odometry
from std_msgs.msg import Header, String

from uav_dmpc_msgs.msg import Formation, PredictedTrajectory, SwarmCommand, SwarmMetrics
from uav_dmpc_msgs.msg import Obstacle as ObstacleMsg

from ..core.config import SLACK_KINDS, SwarmConfig
from ..core.errors import MessageError
from ..core.metrics import MetricsValue
from ..core.mission import Command
from ..core.parameters import config_from_text, config_text
from ..core.plan import STATUS_CODES, STATUS_NAMES, Plan
from ..core.plant import Attitude, read_report
from ..core.scene import FormationChange, Obstacle
from ..core.scheme import NO_ESTIMATE, LeaderEstimate
from ..core.ticks import TickClock
from .cdr import FrameHeader, Stamp, TrajectoryFields, Vec3, accel_stamped_cdr, odometry_cdr, trajectory_cdr

FRAME_ID = 'world'   # REP 103/105: ENU, the fixed frame of the whole run


def tick_stamp(tick: int, dt: float, epoch_ns: int = 0) -> Time:
    """The header stamp of tick k: the run's epoch + k dt (deterministic, not the wall clock)."""
    return time_of(TickClock(dt, int(epoch_ns)).stamp_ns(tick))


def time_of(ns: int) -> Time:
    """A header stamp of ``ns`` nanoseconds."""
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def header(tick: int, dt: float, epoch_ns: int = 0) -> Header:
    return Header(stamp=tick_stamp(tick, dt, epoch_ns), frame_id=FRAME_ID)


def stamp_ns(stamp: Any) -> int:
    """A header stamp (rclpy or rosbags) in ns."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def state_to_odometry(uav_id: int, state: np.ndarray, stamp: Time, attitude: Attitude | None = None) -> Odometry:
    """nav_msgs/Odometry of x = [p, v] (ENU, frame world), with the vehicle's ``attitude`` if it has one.

    The twist is in the child frame uav{i}/base_link, as nav_msgs/Odometry defines it: v rotated
    into the body by the orientation, and the body rates. Without an attitude (level flight, the
    identity) the body's axes are the world's and v is as it is.
    """
    return report_to_odometry(uav_id, _report_of(state, attitude), stamp, attitude)


def state_to_odometry_cdr(uav_id: int, state: np.ndarray, stamp: Time, attitude: Attitude | None = None) -> bytes:
    """state_to_odometry's message, serialized (what the world publishes: no message object built)."""
    return report_to_odometry_cdr(uav_id, _report_of(state, attitude), stamp, attitude)


def _report_of(state: np.ndarray, attitude: Attitude | None) -> np.ndarray:
    return state if attitude is None else np.concatenate([state[:3], attitude.to_body(state[3:6])])


def _odometry_fields(uav_id: int, report: np.ndarray,
                     attitude: Attitude | None) -> tuple[str, tuple[float, ...], tuple[float, ...]]:
    """The child frame, the pose (position, orientation x y z w) and the twist (linear, angular) of a report."""
    orientation, rates = ((0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0)) if attitude is None else \
        (tuple(float(q) for q in attitude.quaternion), tuple(float(r) for r in attitude.body_rates))
    numbers = [float(x) for x in report[:6]]
    return f'uav{int(uav_id)}/base_link', (*numbers[:3], *orientation), (*numbers[3:6], *rates)


def report_to_odometry(uav_id: int, report: np.ndarray, stamp: Time, attitude: Attitude | None) -> Odometry:
    """nav_msgs/Odometry of a vehicle's report [p, v_body] (core.plant.Fleet.report) as it is."""
    child, pose, twist = _odometry_fields(uav_id, report, attitude)
    msg = Odometry()
    msg.header = Header(stamp=stamp, frame_id=FRAME_ID)
    msg.child_frame_id = child
    p, o, v, w = msg.pose.pose.position, msg.pose.pose.orientation, msg.twist.twist.linear, msg.twist.twist.angular
    p.x, p.y, p.z, o.x, o.y, o.z, o.w = pose
    v.x, v.y, v.z, w.x, w.y, w.z = twist
    return msg


def report_to_odometry_cdr(uav_id: int, report: np.ndarray, stamp: Time, attitude: Attitude | None) -> bytes:
    """report_to_odometry's message, serialized (ros.cdr.odometry_cdr)."""
    return odometry_cdr(stamp, FRAME_ID, *_odometry_fields(uav_id, report, attitude))


def odometry_to_state(msg: Any) -> np.ndarray:
    """X = [p, v] (world frame) of an Odometry (rclpy or deserialized); MessageError if not finite.

    The twist is in the child (body) frame: rotated into the world by the orientation, unless that
    is the identity (level flight) or unset (all zero), where it is taken as it is.
    """
    p, v, o = msg.pose.pose.position, msg.twist.twist.linear, msg.pose.pose.orientation
    x = np.array([p.x, p.y, p.z, v.x, v.y, v.z], dtype=float)
    q = (float(o.x), float(o.y), float(o.z), float(o.w))
    if not (np.isfinite(x).all() and np.isfinite(q).all()):
        raise MessageError(f'odometry of {msg.child_frame_id or "a vehicle"} is not finite')
    if q in ((0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0, 0.0)):   # level (all zero: a publisher that set none)
        return x
    norm = float(np.linalg.norm(q))
    if abs(norm - 1.0) > 1e-3:
        raise MessageError(f'odometry of {msg.child_frame_id or "a vehicle"} has an orientation that is not '
                           f'a unit quaternion (|q| = {norm:.4g})')
    if abs(norm - 1.0) > 1e-12:    # as sent when it is unit already: the simulator reads the same numbers
        q = (q[0] / norm, q[1] / norm, q[2] / norm, q[3] / norm)
    return read_report(x, Attitude(q, (0.0, 0.0, 0.0)))


def command_to_msg(u: np.ndarray, stamp: Time) -> AccelStamped:
    msg = AccelStamped()
    msg.header = Header(stamp=stamp, frame_id=FRAME_ID)
    a = msg.accel.linear
    a.x, a.y, a.z = (float(x) for x in u[:3])
    return msg


def command_to_cdr(u: np.ndarray, stamp: Time) -> bytes:
    """command_to_msg's message, serialized (ros.cdr.accel_stamped_cdr): what the agents publish."""
    return accel_stamped_cdr(stamp, FRAME_ID, (float(u[0]), float(u[1]), float(u[2])))


def msg_to_command(msg: Any) -> np.ndarray:
    a = msg.accel.linear
    u = np.array([a.x, a.y, a.z], dtype=float)
    if not np.isfinite(u).all():
        raise MessageError('an acceleration command that is not finite')
    return u


def plan_fields(plan: Plan, dt: float, stamp: Time, run_id: int = 0) -> TrajectoryFields:
    """A PredictedTrajectory's fields of ``plan`` (ros.cdr's), stamped ``stamp``: plan_to_msg's and plan_to_cdr's."""
    estimate = plan.leader_estimate
    leader_state = tuple(float(x) for x in estimate.state) if estimate.known and estimate.state is not None \
        else (0.0,) * 6
    speed, height, inter_uav, obstacle = (float(x) for x in plan.slack)
    return TrajectoryFields(
        FrameHeader(Stamp(int(stamp.sec), int(stamp.nanosec)), FRAME_ID), int(run_id), int(plan.uav_id),
        int(plan.tick), float(dt), plan.states[:, :3], plan.states[:, 3:6], plan.inputs, STATUS_CODES[plan.status],
        plan.solver_status, float(plan.solve_time), float(plan.cost) if math.isfinite(plan.cost) else float('nan'),
        int(plan.iterations), int(plan.fallback_count), int(plan.command_count), speed, height, inter_uav, obstacle,
        tuple(int(j) for j in plan.late_neighbours), int(plan.late_count),
        int(estimate.tick) if estimate.known else NO_ESTIMATE, leader_state,
        Vec3(*(float(x) for x in plan.disturbance[:3])))


def plan_to_msg(plan: Plan, dt: float, epoch_ns: int = 0, run_id: int = 0) -> PredictedTrajectory:
    """The rclpy message of ``plan`` (the nodes publish plan_to_cdr's bytes; this is for tools and tests)."""
    t = plan_fields(plan, dt, tick_stamp(plan.tick, dt, epoch_ns), run_id)
    msg = PredictedTrajectory()
    msg.header = Header(stamp=Time(sec=t.header.stamp.sec, nanosec=t.header.stamp.nanosec), frame_id=t.header.frame_id)
    msg.run_id, msg.uav_id, msg.tick, msg.dt = t.run_id, t.uav_id, t.tick, t.dt
    msg.positions = [Point(x=float(x[0]), y=float(x[1]), z=float(x[2])) for x in t.positions]
    msg.velocities = [Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2])) for v in t.velocities]
    msg.accelerations = [Vector3(x=float(u[0]), y=float(u[1]), z=float(u[2])) for u in t.accelerations]
    msg.status, msg.solver_status, msg.solve_time, msg.cost = t.status, t.solver_status, t.solve_time, t.cost
    msg.iterations, msg.fallback_count, msg.command_count = t.iterations, t.fallback_count, t.command_count
    msg.slack_speed, msg.slack_height, msg.slack_inter_uav, msg.slack_obstacle = \
        t.slack_speed, t.slack_height, t.slack_inter_uav, t.slack_obstacle
    msg.late_neighbours, msg.late_count = list(t.late_neighbours), t.late_count
    msg.leader_tick, msg.leader_state = t.leader_tick, list(t.leader_state)
    msg.disturbance_estimate = Vector3(x=t.disturbance_estimate.x, y=t.disturbance_estimate.y,
                                       z=t.disturbance_estimate.z)
    return msg


def plan_to_cdr(plan: Plan, dt: float, epoch_ns: int = 0, run_id: int = 0, stamp: Time | None = None) -> bytes:
    """plan_to_msg's message, serialized (ros.cdr.trajectory_cdr); ``stamp``: the header's, if not the tick's."""
    return trajectory_cdr(plan_fields(plan, dt, tick_stamp(plan.tick, dt, epoch_ns) if stamp is None else stamp,
                                      run_id))


def msg_to_plan(msg: Any) -> Plan:
    """The Plan of a PredictedTrajectory (rclpy or deserialized from a bag); MessageError if malformed."""
    if len(msg.positions) != len(msg.velocities) or len(msg.accelerations) != len(msg.positions) - 1:
        raise MessageError(f'malformed PredictedTrajectory from uav {msg.uav_id}: {len(msg.positions)} positions, '
                           f'{len(msg.velocities)} velocities, {len(msg.accelerations)} accelerations')
    if isinstance(msg.positions, np.ndarray):      # read from its bytes (ros.cdr.read_trajectory): (n, 3) arrays
        states = np.hstack([msg.positions, msg.velocities])
        inputs = np.array(msg.accelerations, dtype=float).reshape(-1, 3)
    else:
        states = np.array([[p.x, p.y, p.z, v.x, v.y, v.z] for p, v in zip(msg.positions, msg.velocities,
                                                                             strict=True)], dtype=float)
        inputs = np.array([[a.x, a.y, a.z] for a in msg.accelerations], dtype=float).reshape(-1, 3)
    return Plan(uav_id=int(msg.uav_id), tick=int(msg.tick), states=states, inputs=inputs,
                status=STATUS_NAMES.get(int(msg.status), 'unknown'), solver_status=str(msg.solver_status),
                solve_time=float(msg.solve_time), cost=float(msg.cost), iterations=int(msg.iterations),
                fallback_count=int(msg.fallback_count), late_neighbours=tuple(int(j) for j in msg.late_neighbours),
                late_count=int(msg.late_count), leader_estimate=_leader_estimate(msg),
                slack=tuple(float(getattr(msg, f'slack_{kind}', 0.0)) for kind in SLACK_KINDS),   # type: ignore[arg-type]
                disturbance=_disturbance(msg), command_count=int(getattr(msg, 'command_count', 0)))


def _disturbance(msg: Any) -> tuple[float, float, float]:
    """d^ of a plan (0 in a bag recorded before it existed)."""
    d = getattr(msg, 'disturbance_estimate', None)
    return (0.0, 0.0, 0.0) if d is None else (float(d.x), float(d.y), float(d.z))


def _leader_estimate(msg: Any) -> LeaderEstimate:
    """The relayed leader state of a plan (none when leader_tick < 0, or in a bag recorded before it existed)."""
    tick = int(getattr(msg, 'leader_tick', NO_ESTIMATE))
    state = np.array(getattr(msg, 'leader_state', ()), dtype=float)
    if tick < 0 or state.shape != (6,) or not np.isfinite(state).all():
        return LeaderEstimate()
    return LeaderEstimate(tick, state)


def metrics_to_msg(tick: int, dt: float, value: MetricsValue, expected: int, epoch_ns: int = 0,
                   run_id: int = 0) -> SwarmMetrics:
    msg = SwarmMetrics()
    msg.header = header(tick, dt, epoch_ns)
    msg.run_id = int(run_id)
    msg.tick = int(tick)
    for name in MetricsValue.FIELDS:
        setattr(msg, name, float(getattr(value, name)))
    msg.num_uavs = int(value.num_uavs)
    msg.num_uavs_expected = int(expected)
    return msg


def msg_to_metrics(msg: Any) -> MetricsValue:
    """The MetricsValue of a SwarmMetrics message (rclpy or deserialized from a bag)."""
    return MetricsValue(**{f: float(getattr(msg, f)) for f in MetricsValue.FIELDS}, num_uavs=int(msg.num_uavs))


def config_to_msg(cfg: SwarmConfig) -> String:
    """/swarm/config: the run's configuration as the YAML of its flat parameters."""
    return String(data=config_text(cfg))


def msg_to_config(msg: Any, source: str) -> SwarmConfig:
    return config_from_text(str(msg.data), source)


def msg_to_obstacles(msgs: Any) -> tuple[Obstacle, ...]:
    """The core obstacles of uav_dmpc_msgs/Obstacle messages (unchecked: core.scene.obstacles_problem)."""
    return tuple(Obstacle(int(o.id), (float(o.position.x), float(o.position.y)),
                          (float(o.velocity.x), float(o.velocity.y)), float(o.radius)) for o in msgs)


def obstacles_to_msgs(obstacles: Any) -> list[ObstacleMsg]:
    return [ObstacleMsg(id=int(o.id), position=Point(x=float(o.position[0]), y=float(o.position[1]), z=0.0),
                        velocity=Vector3(x=float(o.velocity[0]), y=float(o.velocity[1]), z=0.0),
                        radius=float(o.radius)) for o in obstacles]


def msg_to_formation(msg: Any) -> FormationChange:
    """The core formation change of a uav_dmpc_msgs/Formation (unchecked: core.scene.formation_problem)."""
    return FormationChange(str(msg.shape), float(msg.spacing), tuple(int(i) for i in msg.ids),
                           tuple((float(p.x), float(p.y), float(p.z)) for p in msg.offsets), bool(msg.reassign))


def formation_to_msg(change: FormationChange) -> Formation:
    return Formation(shape=change.shape, spacing=float(change.spacing), ids=[int(i) for i in change.ids],
                     offsets=[Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in change.offsets],
                     reassign=bool(change.reassign))


def command_to_swarm_msg(command: Command, sequence: int, run_id: int, stamp: Time, refused: str = '') -> SwarmCommand:
    """What /swarm/commands carries of a command taken (sequence >= 1) or refused (``refused``: why)."""
    msg = SwarmCommand(header=Header(stamp=stamp, frame_id=FRAME_ID), run_id=int(run_id), sequence=int(sequence),
                       tick=int(command.tick), kind=command.kind, detail=refused or command.describe(),
                       refused=bool(refused))
    if command.formation is not None:
        msg.formation = formation_to_msg(command.formation)
    if command.obstacles is not None:
        msg.obstacles = obstacles_to_msgs(command.obstacles)
    return msg


def swarm_msg_to_command(msg: Any) -> Command:
    """The core Command of a /swarm/commands message (its formation or obstacles as it names them)."""
    kind = str(msg.kind)
    return Command(int(msg.tick), kind, formation=msg_to_formation(msg.formation) if kind == 'formation' else None,
                   obstacles=msg_to_obstacles(msg.obstacles) if kind == 'obstacles' else None)
