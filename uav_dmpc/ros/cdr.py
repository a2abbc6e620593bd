"""Serialized ROS 2 messages written and read directly: the CDR bytes rmw_fastrtps puts on the wire (XCDR1, LE).

rclpy builds a Python object per field and per sequence element, then converts each to C to
serialize it: a tick's MarkerArray (22 markers, 231 points) costs milliseconds that way. A writer
that packs numbers straight into the bytes costs a small part of that, and a publisher sends the
bytes as they are (``Publisher.publish(bytes)``); a raw subscription hands a reader the bytes.
Every message a tick carries between the nodes goes this way: plans (PredictedTrajectory),
odometry and ground truth (nav_msgs/Odometry), commands (geometry_msgs/AccelStamped), markers
(written in ros.markers). The readers return NamedTuples with the messages' field names, so the
conversions take them as they take rclpy's messages. The tests hold every writer to rclpy's
``serialize_message`` and every reader to its ``deserialize_message``, and broken bytes to CdrError.
"""
from __future__ import annotations

import struct
from typing import Any, NamedTuple

import numpy as np

_HEADER = b'\x00\x01\x00\x00'     # the encapsulation: CDR, little endian, no options
_U32 = struct.Struct('<I')
_TIME = struct.Struct('<iI')


class CdrWriter:
    """Appends CDR fields; each is aligned to its size, counted from the end of the encapsulation header."""

    def __init__(self) -> None:
        self.buf = bytearray(_HEADER)

    def align(self, size: int) -> None:
        pad = -(len(self.buf) - len(_HEADER)) % size
        if pad:
            self.buf += b'\x00' * pad

    def u8(self, value: int) -> None:
        self.buf.append(value)

    def u32(self, value: int) -> None:
        self.align(4)
        self.buf += _U32.pack(value)

    def time(self, sec: int, nanosec: int) -> None:
        """builtin_interfaces/Time or Duration: int32 sec, uint32 nanosec."""
        self.align(4)
        self.buf += _TIME.pack(sec, nanosec)

    def string(self, text: str) -> None:
        data = text.encode()
        self.u32(len(data) + 1)
        self.buf += data
        self.buf.append(0)

    def f64_rows(self, rows: np.ndarray) -> None:
        """A sequence of structs of doubles only (geometry_msgs/Point[]): its length, then the numbers row by row."""
        self.u32(len(rows))
        if len(rows):
            self.align(8)
            self.buf += np.ascontiguousarray(rows, dtype='<f8').tobytes()

    def bytes(self) -> bytes:
        return bytes(self.buf)



class CdrError(ValueError):
    """Bytes that are not a whole message of the type they were read as."""


class CdrReader:
    """Reads CDR fields in order, with the writer's alignment; CdrError past the end."""

    def __init__(self, data: bytes) -> None:
        if data[:2] != _HEADER[:2]:
            raise CdrError(f'not little-endian CDR (encapsulation {data[:4].hex()})')
        self.data, self.at = memoryview(data), len(_HEADER)

    def _align(self, size: int) -> None:
        """Skip the padding to a multiple of ``size`` (counted from after the encapsulation header)."""
        self.at += -(self.at - len(_HEADER)) % size

    def _advance(self, size: int, inside: str = 'the message') -> int:
        """The offset of the next ``size`` bytes, which are then passed; CdrError if the data end inside them."""
        start, end = self.at, self.at + size
        if end > len(self.data):
            raise CdrError(f'{len(self.data)} bytes end inside {inside}')
        self.at = end
        return start

    def _take(self, fmt: struct.Struct, size: int) -> tuple[Any, ...]:
        self._align(size)
        return fmt.unpack_from(self.data, self._advance(fmt.size))

    def scalars(self, fmt: struct.Struct, size: int) -> tuple[Any, ...]:
        """Fields read together (``fmt``, no padding between them), aligned to ``size`` first."""
        return self._take(fmt, size)

    def u8(self) -> int:
        return int(self._take(_U8, 1)[0])

    def u32(self) -> int:
        return int(self._take(_U32, 4)[0])

    def string(self) -> str:
        size = self.u32()
        end = self.at + size
        if size < 1 or end > len(self.data):
            raise CdrError(f'a string of {size} bytes at byte {self.at} of {len(self.data)}')
        text = bytes(self.data[self.at:end - 1]).decode('utf-8', errors='replace')
        self.at = end
        return text

    def f64_rows(self, width: int, most: int) -> np.ndarray:
        """A sequence of structs of ``width`` doubles, at most ``most`` long: (n, width), a copy."""
        n = self.u32()
        if n > most:
            raise CdrError(f'a sequence of {n} elements (at most {most} here)')
        if not n:
            return np.zeros((0, width))
        self._align(8)
        start = self._advance(8 * width * n, f'a sequence of {n}')
        return np.frombuffer(self.data, dtype='<f8', count=width * n, offset=start).reshape(n, width).copy()

    def skip(self, count: int, size: int) -> None:
        """``count`` bytes of fields not needed, aligned to ``size`` first, passed over (CdrError past the end)."""
        self._align(size)
        self._advance(count)

    def skip_sequence(self, element: int, size: int) -> None:
        """A sequence of ``element``-byte elements aligned to ``size``, passed over (CdrError past the end)."""
        n = self.u32()
        if n:
            self._align(size)
            self._advance(n * element, f'a sequence of {n}')

    def finish(self, what: str) -> None:
        """The end of the message: at most the padding to 4 some writers add may follow (CdrError otherwise)."""
        if not 0 <= len(self.data) - self.at <= 3:
            raise CdrError(f'{len(self.data)} bytes, not the {self.at} of {what}')

    def u32s(self, most: int) -> tuple[int, ...]:
        n = self.u32()
        if n > most:
            raise CdrError(f'a sequence of {n} elements (at most {most} here)')
        return tuple(int(x) for x in self._take(struct.Struct(f'<{n}I'), 4)) if n else ()


_U8 = struct.Struct('<B')


class Stamp(NamedTuple):
    """builtin_interfaces/Time as read: the fields rclpy's and rosbags' messages have."""

    sec: int
    nanosec: int


class FrameHeader(NamedTuple):
    """std_msgs/Header as read."""

    stamp: Stamp
    frame_id: str


class Vec3(NamedTuple):
    x: float
    y: float
    z: float


class TrajectoryFields(NamedTuple):
    """A uav_dmpc_msgs/PredictedTrajectory read from its bytes, by its field names.

    The points are (n, 3) arrays, not a Python object each: ros.conversions.msg_to_plan and
    ros.validation.plan_problem take this as they take rclpy's message.
    """

    header: FrameHeader
    run_id: int
    uav_id: int
    tick: int
    dt: float
    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray
    status: int
    solver_status: str
    solve_time: float
    cost: float
    iterations: int
    fallback_count: int
    command_count: int
    slack_speed: float
    slack_height: float
    slack_inter_uav: float
    slack_obstacle: float
    late_neighbours: tuple[int, ...]
    late_count: int
    leader_tick: int
    leader_state: tuple[float, ...]
    disturbance_estimate: Vec3


_STAMP = struct.Struct('<iI')
_IDS_TICK_DT = struct.Struct('<QIId')          # run_id (8-aligned), uav_id, tick, dt (8-aligned again)
_TIMES = struct.Struct('<dd3I')                 # solve_time, cost; iterations, fallback_count, command_count
_SLACKS = struct.Struct('<4d')
_LEADER = struct.Struct('<q6d3d')              # leader_tick, leader_state, disturbance_estimate


def read_trajectory(data: bytes, most_points: int) -> TrajectoryFields:
    """The fields of a serialized PredictedTrajectory; CdrError if the bytes are not one.

    ``most_points``: the longest sequence taken (a receiver's horizon + 1): a longer one is not read.
    """
    r = CdrReader(data)
    sec, nanosec = r.scalars(_STAMP, 4)
    header = FrameHeader(Stamp(sec, nanosec), r.string())
    run_id, uav_id, tick, dt = r.scalars(_IDS_TICK_DT, 8)
    positions = r.f64_rows(3, most_points)
    velocities = r.f64_rows(3, most_points)
    accelerations = r.f64_rows(3, most_points)
    status = r.u8()
    solver_status = r.string()
    solve_time, cost, iterations, fallback_count, command_count = r.scalars(_TIMES, 8)
    speed, height, inter_uav, obstacle = r.scalars(_SLACKS, 8)
    late = r.u32s(most_points * 64)
    late_count = r.u32()
    leader_tick, *rest = r.scalars(_LEADER, 8)
    return TrajectoryFields(header, run_id, uav_id, tick, dt, positions, velocities, accelerations, status,
                            solver_status, solve_time, cost, iterations, fallback_count, command_count, speed, height,
                            inter_uav, obstacle,
                            late, late_count, leader_tick, tuple(rest[:6]), Vec3(*rest[6:]))


class Quat(NamedTuple):
    x: float
    y: float
    z: float
    w: float


class Pose(NamedTuple):
    position: Vec3
    orientation: Quat


class Twist(NamedTuple):
    linear: Vec3
    angular: Vec3


class PoseWithCovariance(NamedTuple):
    pose: Pose                # the covariance is not read: no node uses it


class TwistWithCovariance(NamedTuple):
    twist: Twist


class OdometryFields(NamedTuple):
    """A nav_msgs/Odometry read from its bytes, by its field names (ros.conversions.odometry_to_state takes it)."""

    header: FrameHeader
    child_frame_id: str
    pose: PoseWithCovariance
    twist: TwistWithCovariance


_POSE7 = struct.Struct('<7d')       # position, orientation (x, y, z, w)
_TWIST6 = struct.Struct('<6d')      # linear, angular
_NO_COVARIANCE = bytes(36 * 8)      # float64[36], row-major: all zero (unknown), as written here


def odometry_cdr(stamp: Stamp | Any, frame_id: str, child_frame_id: str, pose: tuple[float, ...],
                 twist: tuple[float, ...]) -> bytes:
    """The serialized nav_msgs/Odometry: ``pose`` (position, orientation x y z w), ``twist`` (linear, angular).

    The covariances are zero, as a default-constructed message has them. rclpy's message object
    and its serializer cost several times these bytes (bench/tick_breakdown.py, odometry out).
    """
    w = CdrWriter()
    w.time(int(stamp.sec), int(stamp.nanosec))
    w.string(frame_id)
    w.string(child_frame_id)
    w.align(8)
    w.buf += _POSE7.pack(*pose)
    w.buf += _NO_COVARIANCE
    w.buf += _TWIST6.pack(*twist)
    w.buf += _NO_COVARIANCE
    return w.bytes()


def read_odometry(data: bytes) -> OdometryFields:
    """The fields of a serialized nav_msgs/Odometry but its covariances; CdrError if the bytes are not one."""
    r = CdrReader(data)
    sec, nanosec = r.scalars(_STAMP, 4)
    header = FrameHeader(Stamp(sec, nanosec), r.string())
    child = r.string()
    px, py, pz, ox, oy, oz, ow = r.scalars(_POSE7, 8)
    r.skip(len(_NO_COVARIANCE), 8)
    lx, ly, lz, ax, ay, az = r.scalars(_TWIST6, 8)
    r.skip(len(_NO_COVARIANCE), 8)
    r.finish('an Odometry with these frame ids')
    return OdometryFields(header, child, PoseWithCovariance(Pose(Vec3(px, py, pz), Quat(ox, oy, oz, ow))),
                          TwistWithCovariance(Twist(Vec3(lx, ly, lz), Vec3(ax, ay, az))))


def trajectory_cdr(t: TrajectoryFields) -> bytes:
    """The serialized PredictedTrajectory of ``t`` (read_trajectory's fields): what the agents and the leader publish.

    rclpy's message would build a Python object per point, to be converted back for its serializer.
    """
    w = CdrWriter()
    w.time(int(t.header.stamp.sec), int(t.header.stamp.nanosec))
    w.string(t.header.frame_id)
    w.align(8)
    w.buf += _IDS_TICK_DT.pack(t.run_id, t.uav_id, t.tick, t.dt)
    w.f64_rows(t.positions)
    w.f64_rows(t.velocities)
    w.f64_rows(t.accelerations)
    w.u8(t.status)
    w.string(t.solver_status)
    w.align(8)
    w.buf += _TIMES.pack(t.solve_time, t.cost, t.iterations, t.fallback_count, t.command_count)
    w.align(8)
    w.buf += _SLACKS.pack(t.slack_speed, t.slack_height, t.slack_inter_uav, t.slack_obstacle)
    w.u32(len(t.late_neighbours))
    w.buf += struct.pack(f'<{len(t.late_neighbours)}I', *t.late_neighbours)
    w.u32(t.late_count)
    if len(t.leader_state) != 6:
        raise ValueError(f'leader_state has {len(t.leader_state)} numbers, not 6')
    w.align(8)
    w.buf += _LEADER.pack(t.leader_tick, *t.leader_state, *t.disturbance_estimate)
    return w.bytes()


class Accel(NamedTuple):
    linear: Vec3
    angular: Vec3


class AccelStampedFields(NamedTuple):
    """A geometry_msgs/AccelStamped read from its bytes, by its field names (msg_to_command takes it)."""

    header: FrameHeader
    accel: Accel


def accel_stamped_cdr(stamp: Stamp | Any, frame_id: str, linear: tuple[float, ...],
                      angular: tuple[float, ...] = (0.0, 0.0, 0.0)) -> bytes:
    """The serialized geometry_msgs/AccelStamped (an agent's command)."""
    w = CdrWriter()
    w.time(int(stamp.sec), int(stamp.nanosec))
    w.string(frame_id)
    w.align(8)
    w.buf += _TWIST6.pack(*linear, *angular)
    return w.bytes()


def read_accel_stamped(data: bytes) -> AccelStampedFields:
    """The fields of a serialized geometry_msgs/AccelStamped; CdrError if the bytes are not one."""
    r = CdrReader(data)
    sec, nanosec = r.scalars(_STAMP, 4)
    header = FrameHeader(Stamp(sec, nanosec), r.string())
    lx, ly, lz, ax, ay, az = r.scalars(_TWIST6, 8)
    r.finish('an AccelStamped with this frame id')
    return AccelStampedFields(header, Accel(Vec3(lx, ly, lz), Vec3(ax, ay, az)))
