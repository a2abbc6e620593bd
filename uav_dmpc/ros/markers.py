"""visualization_msgs/MarkerArray of the swarm for RViz / Foxglove: UAVs, horizons, obstacles.

The markers of a tick are described once (``describe``) and rendered either as rclpy's message
(``swarm_markers``) or as its serialized bytes written directly (``swarm_markers_cdr``, ros.cdr),
which the metrics node publishes: the same bytes, at a small part of the cost.
"""
from __future__ import annotations

import struct
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from ..core.config import Safety
from ..core.plan import Plan
from .cdr import CdrReader, CdrWriter, FrameHeader, Stamp

Colour = tuple[float, float, float, float]     # r, g, b, a
LEADER: Colour = (0.9, 0.2, 0.1, 1.0)
TRACKER: Colour = (0.1, 0.4, 0.9, 1.0)
HORIZON: Colour = (0.1, 0.7, 0.3, 0.8)
SAFE: Colour = (0.8, 0.1, 0.1, 0.5)
DETECT: Colour = (0.9, 0.7, 0.1, 0.2)
_NONE: Colour = (0.0, 0.0, 0.0, 0.0)
_ORIGIN = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class MarkerSpec:
    """The fields of one Marker that are not their defaults (the orientation is the identity, a Quaternion's own)."""

    ns: str
    id: int
    type: int
    action: int
    position: tuple[float, float, float] = _ORIGIN
    scale: tuple[float, float, float] = _ORIGIN
    colour: Colour = _NONE
    points: np.ndarray | None = None      # (n, 3) of a line strip


def describe(plans: Mapping[int, Plan], obstacles: np.ndarray, safety: Safety, height: float = 2.0,
             radii: np.ndarray | None = None, gone: int = 0) -> list[MarkerSpec]:
    """The markers of a tick: ``plans`` maps uav_id -> core Plan (0 = leader).

    The obstacles' centres at the tick with their ``radii``; ``gone``: obstacle markers shown before, beyond
    these, are deleted.
    """
    out = []
    for uav, plan in sorted(plans.items()):
        x = plan.state
        out.append(MarkerSpec('uavs', uav, Marker.SPHERE, Marker.ADD, (float(x[0]), float(x[1]), float(x[2])),
                              (0.8, 0.8, 0.8), LEADER if uav == 0 else TRACKER))
        out.append(MarkerSpec('horizons', uav, Marker.LINE_STRIP, Marker.ADD, scale=(0.1, 0.0, 0.0), colour=HORIZON,
                              points=np.asarray(plan.states, dtype=float)[:, :3]))
    for h, (ox, oy) in enumerate(obstacles):
        r = 0.0 if radii is None else float(radii[h])
        for ns, radius, colour in (('obstacle_safety', safety.obstacle_distance + r, SAFE),
                                   ('obstacle_detection', safety.detection_range + r, DETECT)):
            out.append(MarkerSpec(ns, h, Marker.CYLINDER, Marker.ADD, (float(ox), float(oy), height),
                                  (2.0 * radius, 2.0 * radius, 2 * height), colour))
    for h in range(len(obstacles), gone):      # a smaller obstacle set: the markers of those gone
        for ns in ('obstacle_safety', 'obstacle_detection'):
            out.append(MarkerSpec(ns, h, Marker.ARROW, Marker.DELETE))
    return out


def to_message(header: Header, specs: list[MarkerSpec]) -> MarkerArray:
    out = MarkerArray()
    for s in specs:
        m = Marker(header=header, ns=s.ns, id=s.id, type=s.type, action=s.action)
        if s.action == Marker.ADD:
            m.pose.position = Point(x=s.position[0], y=s.position[1], z=s.position[2])
            m.scale.x, m.scale.y, m.scale.z = s.scale
            m.color = ColorRGBA(r=s.colour[0], g=s.colour[1], b=s.colour[2], a=s.colour[3])
        if s.points is not None:
            m.points = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in s.points]
        out.markers.append(m)
    return out


def _tail() -> bytes:
    """A Marker's fields after ``points``, all empty; they start 4-aligned and align to 4 at most: fixed bytes."""
    w = CdrWriter()
    w.u32(0)                                  # colors
    w.string('')                              # texture_resource
    w.time(0, 0)                              # texture: header, format, data
    w.string('')
    w.string('')
    w.u32(0)
    w.u32(0)                                  # uv_coordinates
    w.string('')                              # text
    w.string('')                              # mesh_resource
    w.string('')                              # mesh_file: filename, data
    w.u32(0)
    w.u8(0)                                   # mesh_use_embedded_materials
    return w.bytes()[4:]


_TAIL = _tail()
_IDS = struct.Struct('<3i')
_POSE = struct.Struct('<10d4f')     # position, orientation (x, y, z, w), scale; colour (r, g, b, a)
_LIFETIME = b'\x00' * 8 + b'\x00'  # lifetime 0 (for good), frame_locked false


def to_cdr(stamp: Time | Stamp, frame_id: str, specs: list[MarkerSpec]) -> bytes:
    """The serialized MarkerArray of ``specs``, every marker under the header (stamp, frame_id)."""
    w = CdrWriter()
    w.u32(len(specs))
    frame = frame_id.encode()
    header = struct.pack('<iII', stamp.sec, stamp.nanosec, len(frame) + 1) + frame + b'\x00'
    for s in specs:
        w.align(4)
        w.buf += header
        w.string(s.ns)
        w.align(4)
        w.buf += _IDS.pack(s.id, s.type, s.action)
        w.align(8)
        w.buf += _POSE.pack(*s.position, 0.0, 0.0, 0.0, 1.0, *s.scale, *s.colour)    # a Quaternion's default is w = 1
        w.buf += _LIFETIME
        w.f64_rows(_NO_POINTS if s.points is None else s.points)
        w.buf += _TAIL
    return w.bytes()


_NO_POINTS = np.zeros((0, 3))


def swarm_markers(header: Header, plans: Mapping[int, Plan], obstacles: np.ndarray, safety: Safety,
                  height: float = 2.0, radii: np.ndarray | None = None, gone: int = 0) -> MarkerArray:
    """One marker array for a tick (``describe``), as rclpy's message."""
    return to_message(header, describe(plans, obstacles, safety, height, radii, gone))


def swarm_markers_cdr(header: Header | FrameHeader, plans: Mapping[int, Plan], obstacles: np.ndarray, safety: Safety,
                      height: float = 2.0, radii: np.ndarray | None = None, gone: int = 0) -> bytes:
    """The same marker array serialized (what ``serialize_message(swarm_markers(...))`` gives)."""
    return to_cdr(header.stamp, header.frame_id, describe(plans, obstacles, safety, height, radii, gone))


_MARKER_IDS = struct.Struct('<3i')            # id, type, action
_MARKER_POSE = struct.Struct('<10d')          # pose (position, orientation), scale
_MARKER_COLOUR = struct.Struct('<4f')
_MARKER_TIME = struct.Struct('<iI')           # lifetime (builtin_interfaces/Duration)


def read_marker_stamps(data: bytes) -> tuple[Stamp, ...]:
    """Each marker's header stamp of a serialized MarkerArray, every field walked; CdrError if it is not one.

    What the recorder checks of the markers (their tick), at a fraction of rclpy's decoding: rclpy
    builds a Python object per marker, pose, point and texture.
    """
    r = CdrReader(data)
    stamps = []
    for _ in range(r.u32()):
        sec, nanosec = r.scalars(_MARKER_TIME, 4)
        stamps.append(Stamp(sec, nanosec))
        r.string()                            # frame_id
        r.string()                            # ns
        r.skip(_MARKER_IDS.size, 4)
        r.skip(_MARKER_POSE.size, 8)
        r.skip(_MARKER_COLOUR.size, 4)
        r.skip(_MARKER_TIME.size, 4)
        r.skip(1, 1)                      # frame_locked
        r.skip_sequence(24, 8)                # points
        r.skip_sequence(16, 4)                # colors
        r.string()                            # texture_resource
        r.skip(_MARKER_TIME.size, 4)               # texture: its header, format, data
        r.string()
        r.string()
        r.skip_sequence(1, 1)
        r.skip_sequence(8, 4)                 # uv_coordinates
        r.string()                            # text
        r.string()                            # mesh_resource
        r.string()                            # mesh_file: filename, data
        r.skip_sequence(1, 1)
        r.skip(1, 1)                      # mesh_use_embedded_materials
    r.finish(f'a MarkerArray of {len(stamps)} markers')
    return tuple(stamps)
