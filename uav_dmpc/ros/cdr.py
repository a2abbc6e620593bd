"""Serialized ROS 2 messages written directly: the CDR bytes rmw_fastrtps puts on the wire (XCDR1, little endian).

rclpy builds a Python object per field and per sequence element, then converts each to C to
serialize it: a tick's MarkerArray (22 markers, 231 points) costs milliseconds that way. A writer
that packs numbers straight into the bytes costs a small part of that, and a publisher sends the
bytes as they are (``Publisher.publish(bytes)``). The tests hold every message written here to
rclpy's own ``serialize_message`` of the same message, byte for byte.
"""
from __future__ import annotations

import struct

import numpy as np

_HEADER = b'\x00\x01\x00\x00'     # the encapsulation: CDR, little endian, no options
_I32, _U32 = struct.Struct('<i'), struct.Struct('<I')
_F32X4, _F64X3, _F64X4 = struct.Struct('<4f'), struct.Struct('<3d'), struct.Struct('<4d')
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

    def i32(self, value: int) -> None:
        self.align(4)
        self.buf += _I32.pack(value)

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

    def f64x3(self, x: float, y: float, z: float) -> None:
        self.align(8)
        self.buf += _F64X3.pack(x, y, z)

    def f64x4(self, x: float, y: float, z: float, w: float) -> None:
        self.align(8)
        self.buf += _F64X4.pack(x, y, z, w)

    def f32x4(self, values: tuple[float, float, float, float]) -> None:
        self.align(4)
        self.buf += _F32X4.pack(*values)

    def f64_rows(self, rows: np.ndarray) -> None:
        """A sequence of structs of doubles only (geometry_msgs/Point[]): its length, then the numbers row by row."""
        self.u32(len(rows))
        if len(rows):
            self.align(8)
            self.buf += np.ascontiguousarray(rows, dtype='<f8').tobytes()

    def bytes(self) -> bytes:
        return bytes(self.buf)

