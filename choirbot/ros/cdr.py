"""The serialized (CDR) form of the few standard messages every lockstep step carries.

rclpy publishes and takes ``bytes`` as well as message objects. Building a message
object and converting it costs more than the control law on these machines: an
``Odometry()`` alone takes about 40 us (two 36-double covariances), its publish
another 40, while its bytes packed here publish in under 35 us with the take included
(``scripts/bench_formation.py --profile`` shows where a step's time goes). The bytes
are what rclpy would have sent, padding aside (``tests/test_cdr.py`` checks each against
``rclpy.serialization``), so any ROS 2 node reads them as usual.

CDR (XCDR1, what Fast DDS sends by default): a 4-byte encapsulation header (byte 1:
endianness), then the fields in order, each aligned to its own size counted from the
end of that header; a string is its length with the NUL, its bytes, the NUL; a
sequence is its length, then its items.
"""

from __future__ import annotations

import struct

import numpy as np

from choirbot.core.auth import UNSIGNED

_LE = b"\x00\x01\x00\x00"  # encapsulation: CDR, little endian
_COVARIANCE = bytes(36 * 8)  # the zero 6x6 covariance every simulated Odometry carries
_V3 = struct.Struct("<3d")
_V6 = struct.Struct("<6d")
_TIME = struct.Struct("<iI")
_POSE = struct.Struct("<7d")
_NEIGHBOR_HEAD = struct.Struct("<iiQiII")  # sender, recipient, round, stamp, shape's length
_OPTIMIZATION_HEAD = struct.Struct("<iIQQIiII")  # sender, solve, start, round, newest, stamp, shape's length


def split_ns(stamp_ns: int) -> tuple[int, int]:
    """(sec, nanosec) of a builtin_interfaces/Time for ``stamp_ns``."""
    return stamp_ns // 10**9, stamp_ns % 10**9


def _string(text: str, offset: int) -> bytes:
    """A CDR string at ``offset`` (counted after the encapsulation) that starts 4-aligned."""
    data = text.encode() + b"\x00"
    return struct.pack("<I", len(data)) + data + bytes(-(offset + 4 + len(data)) % 4)


def _header_tail(frame_id: str) -> bytes:
    """A std_msgs/Header's frame_id after its stamp, padded to the next 4-byte boundary."""
    return _string(frame_id, _TIME.size)


def clock_bytes(stamp_ns: int) -> bytes:
    """rosgraph_msgs/Clock."""
    return _LE + _TIME.pack(*split_ns(stamp_ns))


def vector3_bytes(x: float, y: float, z: float) -> bytes:
    """geometry_msgs/Vector3."""
    return _LE + _V3.pack(x, y, z)


def twist_bytes(v: float, w: float, stamped: bool = False, stamp_ns: int | None = None) -> bytes:
    """geometry_msgs/Twist of (v, w) (linear.x, angular.z), or TwistStamped stamped
    ``stamp_ns`` (zero if None) with an empty frame_id."""
    twist = _V6.pack(v, 0.0, 0.0, 0.0, 0.0, w)
    if not stamped:
        return _LE + twist
    head = _TIME.pack(*split_ns(stamp_ns or 0)) + _header_tail("")
    return _LE + head + bytes(-len(head) % 8) + twist


def read_twist(data: bytes, stamped: bool = False) -> tuple[float, float]:
    """(linear.x, angular.z) of a serialized Twist (or TwistStamped)."""
    order = _order(data)
    at = 4
    if stamped:
        (frame_len,) = struct.unpack_from(order + "I", data, 4 + _TIME.size)
        at = _align(4 + _TIME.size + 4 + frame_len, 8)
    values = struct.unpack_from(order + "6d", data, at)
    return values[0], values[5]


def read_vector3(data: bytes) -> tuple[float, float, float]:
    return struct.unpack_from(_order(data) + "3d", data, 4)


class OdometryWriter:
    """nav_msgs/Odometry of one robot, whose frames never change: what varies is packed
    into a fixed template (covariances zero, as Gazebo's diff drive leaves them)."""

    def __init__(self, frame_id: str, child_frame_id: str) -> None:
        tail = _header_tail(frame_id)
        at = _TIME.size + len(tail)
        child = _string(child_frame_id, at)
        at += len(child)
        self._frames = tail + child + bytes(-at % 8)

    def pack(self, stamp_ns: int, x: float, y: float, qz: float, qw: float, v: float, vy: float, w: float,
             z: float = 0.0, vz: float = 0.0) -> bytes:  # fmt: skip
        """Pose (x, y, z) with the heading's orientation (0, 0, qz, qw); twist (v, vy, vz) and (0, 0, w)."""
        return b"".join(
            (
                _LE,
                _TIME.pack(*split_ns(stamp_ns)),
                self._frames,
                _POSE.pack(x, y, z, 0.0, 0.0, qz, qw),
                _COVARIANCE,
                _V6.pack(v, vy, vz, 0.0, 0.0, w),
                _COVARIANCE,
            )
        )


def read_odometry(data: bytes) -> tuple[int, np.ndarray]:
    """Stamp (ns) and the 13 values of a serialized nav_msgs/Odometry, as
    :class:`choirbot.ros.pose.Pose` orders them: position, orientation (x, y, z, w),
    linear and angular velocity.

    Every robot's odometry is read by several nodes at every step; rclpy's conversion
    of the whole message (two 36-double covariances) costs about 10x this.
    """
    order = _order(data)
    sec, nanosec, frame_len = struct.unpack_from(order + "iII", data, 4)
    at = _align(16 + frame_len, 4)  # past header.frame_id (its length counts the NUL)
    (child_len,) = struct.unpack_from(order + "I", data, at)
    at = _align(at + 4 + child_len, 8)
    pose = struct.unpack_from(order + "7d", data, at)
    twist = struct.unpack_from(order + "6d", data, at + 8 * (7 + 36))
    return sec * 10**9 + nanosec, np.array(pose + twist)


def neighbor_data_bytes(sender: int, recipient: int, round_number: int, stamp_ns: int, shape: tuple[int, ...],
                        payload: list[float], sequence: int = 0) -> bytes:  # fmt: skip
    """choirbot_interfaces/NeighborData, its tag zero (:func:`choirbot.core.auth.sign` signs it)."""
    head = _NEIGHBOR_HEAD.pack(sender, recipient, round_number, *split_ns(stamp_ns), len(shape))
    return _with_array(head, shape, payload, sequence)


def read_neighbor_data(data: bytes) -> tuple[int, int, int, tuple[int, ...], tuple[float, ...]]:
    """(sender, recipient, round, shape, payload) of a serialized NeighborData."""
    order = _order(data)
    sender, recipient, round_number, _, _, rank = struct.unpack_from(order + "iiQiII", data, 4)
    return (sender, recipient, round_number, *_read_array(data, order, 4 + _NEIGHBOR_HEAD.size, rank))


def optimization_data_bytes(sender: int, solve: int, start: int, round_number: int, newest: int, stamp_ns: int,
                            shape: tuple[int, ...], payload: list[float], sequence: int = 0) -> bytes:  # fmt: skip
    """choirbot_interfaces/OptimizationData, its tag zero (as :func:`neighbor_data_bytes`)."""
    head = _OPTIMIZATION_HEAD.pack(sender, solve, start, round_number, newest, *split_ns(stamp_ns), len(shape))
    return _with_array(head, shape, payload, sequence)


def read_optimization_data(data: bytes) -> tuple[int, int, int, int, int, tuple[int, ...], tuple[float, ...]]:
    """(sender, solve, start, round, newest, shape, payload) of a serialized OptimizationData."""
    order = _order(data)
    sender, solve, start, round_number, newest, _, _, rank = struct.unpack_from(order + "iIQQIiII", data, 4)
    head = (sender, solve, start, round_number, newest)
    return (*head, *_read_array(data, order, 4 + _OPTIMIZATION_HEAD.size, rank))


def _with_array(head: bytes, shape: tuple[int, ...], payload: list[float], sequence: int) -> bytes:
    """A message ending in ``uint32[] shape, float64[] payload, uint64 sequence,
    uint8[32] tag`` (its head packed, the shape's length last), the tag zero."""
    body = struct.pack(f"<{len(shape)}I", *shape)
    at = len(head) + len(body) + 4
    count = struct.pack("<I", len(payload))
    pad = bytes(-at % 8)  # before the payload's doubles, or else before the sequence
    return with_trailer(b"".join((_LE, head, body, count, pad, struct.pack(f"<{len(payload)}d", *payload))), sequence)


def with_trailer(message: bytes, sequence: int) -> bytes:
    """``message`` (serialized) followed by ``uint64 sequence, uint8[32] tag``, the tag
    zero until signed: the bytes of a message whose fields are ``message``'s and then
    those two (``choirbot_interfaces/SignedTwist`` is a TwistStamped's so)."""
    pad = bytes(-(len(message) - 4) % 8)
    return message + pad + struct.pack("<Q", sequence) + UNSIGNED


def _read_array(data: bytes, order: str, at: int, rank: int) -> tuple[tuple[int, ...], tuple[float, ...]]:
    """The shape (of ``rank`` numbers, at ``at``) and payload ending a message."""
    shape = struct.unpack_from(f"{order}{rank}I", data, at)
    at += 4 * rank
    (count,) = struct.unpack_from(order + "I", data, at)
    at = _align(at + 4, 8) if count else at + 4
    return shape, struct.unpack_from(f"{order}{count}d", data, at)


def _order(data: bytes) -> str:
    return "<" if data[1] & 1 else ">"


def _align(at: int, size: int) -> int:
    """``at`` (an offset in the whole buffer) moved to the next multiple of ``size``
    counted from the end of the 4-byte encapsulation."""
    return at + (-(at - 4) % size)
