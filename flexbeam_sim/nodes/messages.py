"""
The `sim` node's output messages, encoded straight to CDR bytes.

The node publishes the bytes (rclpy's `Publisher.publish` takes a
serialized message as well as a message object) and hands the same bytes
to a recorder.  Building a message object field by field and converting it
to C cost several times a model step per message (docs/realtime.md); the
outputs have a fixed layout, so each is one `struct` pack into a template.

The layout is the one rmw_fastrtps writes (XCDR1, little endian: a 4-byte
encapsulation header, then each field aligned to its size counted from
the end of the header).  test/test_nodes_messages.py checks every encoder
against rclpy's own serialization and round trip.
"""
from __future__ import annotations

import functools
import math
import struct

from diagnostic_msgs.msg import DiagnosticArray
from diagnostic_msgs.msg import DiagnosticStatus
from diagnostic_msgs.msg import KeyValue
from flexbeam_sim.bag.writer import serialize_exact
from flexbeam_sim.sim import description
from flexbeam_sim.sim.engine import HUB_JOINT
from geometry_msgs.msg import Point
import numpy as np
from sensor_msgs.msg import JointState
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker

OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR

# Drawn width of the beam: its real thickness (under a millimetre) would be
# invisible next to a 0.76 m arm.
MARKER_WIDTH = 0.01
MARKER_COLOR = ColorRGBA(r=0.55, g=0.6, b=0.7, a=1.0)
MARKER_MAX_POINTS = description.DRAWN_POINTS

_HEADER = b'\x00\x01\x00\x00'     # CDR, little endian
_FLOAT64 = struct.Struct('<4sd')
_CLOCK = struct.Struct('<4siI')
_STAMP = struct.Struct('<iI')
# sensor_msgs/JointState with frame_id '' and one joint: stamp, frame_id (length
# 1, its NUL and 3 bytes of padding), name [HUB_JOINT], then position, velocity,
# effort of one value each (a count, padding to 8, the double).
_NAME = HUB_JOINT.encode() + b'\x00'
_JOINT_STATE = struct.Struct(f'<4siII4xII{len(_NAME)}s{-(4 + 4 + len(_NAME)) % 4}x'
                             'Id' 'I4xd' 'I4xd')


def nanoseconds(t) -> int:
    """Give a builtin_interfaces/Time as nanoseconds."""
    return t.sec * 1_000_000_000 + t.nanosec


def _split(ns: int) -> tuple[int, int]:
    return ns // 1_000_000_000, ns % 1_000_000_000


def float64(value: float) -> bytes:
    """Encode a std_msgs/Float64."""
    return _FLOAT64.pack(_HEADER, value)


def clock(ns: int) -> bytes:
    """Encode a rosgraph_msgs/Clock at `ns` nanoseconds."""
    return _CLOCK.pack(_HEADER, *_split(ns))


def joint_state(ns: int, angle: float, rate: float, torque: float,
                beam: tuple[np.ndarray, np.ndarray] | None = None) -> bytes:
    """
    Encode a sensor_msgs/JointState: the hub joint (effort = hub torque), then the beam's.

    `beam` is (positions, velocities) of the beam joints in
    description.joint_names order (description.beam_joints); their effort
    is 0: they are passive, no actuator drives them (as the URDF's effort
    limit 0 says).
    """
    sec, nanosec = _split(ns)
    if beam is None or len(beam[0]) == 0:
        return _JOINT_STATE.pack(_HEADER, sec, nanosec, 1, 1, len(_NAME), _NAME,
                                 1, angle, 1, rate, 1, torque)
    positions, velocities = beam
    template, offsets = _joint_state_template(len(positions) // 2)
    data = bytearray(template)
    _STAMP.pack_into(data, 4, sec, nanosec)
    for offset, first, rest in zip(offsets, (angle, rate, torque), (positions, velocities, None)):
        values = np.frombuffer(data, dtype='<f8', count=len(positions) + 1, offset=offset)
        values[0] = first
        if rest is not None:
            values[1:] = rest
    return bytes(data)


@functools.lru_cache(maxsize=8)
def _joint_state_template(segments: int) -> tuple[bytes, tuple[int, int, int]]:
    """
    Give a JointState of the hub and `segments` beam pieces in CDR, and its arrays' offsets.

    The offsets of position, velocity and effort are found by sentinels, as
    the marker's points are; the beam efforts stay 0.
    """
    names = description.joint_names(segments)
    sentinels = (0.7853981633974483e-300, 0.6853981633974483e-300, 0.5853981633974483e-300)
    rest = [0.0] * (len(names) - 1)
    msg = JointState(name=list(names), position=[sentinels[0]] + rest,
                     velocity=[sentinels[1]] + rest,
                     effort=[sentinels[2]] + rest)
    data = serialize_exact(msg)
    offsets = tuple(data.index(struct.pack('<d', s)) for s in sentinels)
    return data, offsets


@functools.lru_cache(maxsize=8)
def _marker_template(frame_id: str, vertices: int) -> tuple[bytes, int]:
    """
    Give a beam marker with `vertices` points in CDR, and the byte offset of its points.

    Everything but the stamp and the points is the same in every marker of
    a run; the points are found by a sentinel value, so the offset is
    rmw's own and not a computation of ours.
    """
    msg = Marker()
    msg.header.frame_id = frame_id
    msg.ns = 'beam'
    msg.id = 0
    msg.type = Marker.LINE_STRIP
    msg.action = Marker.ADD
    msg.pose.orientation.w = 1.0
    msg.scale.x = MARKER_WIDTH
    msg.color = MARKER_COLOR
    sentinel = 0.7853981633974483e-300
    msg.points = [Point(x=sentinel)] + [Point() for _ in range(vertices - 1)]
    data = serialize_exact(msg)
    offset = data.index(struct.pack('<d', sentinel))
    return data[:offset] + bytes(8) + data[offset + 8:], offset


def beam_marker(ns: int, frame_id: str, angle: float, hub_radius: float,
                x: np.ndarray, v: np.ndarray) -> bytes:
    """
    Encode a visualization_msgs/Marker LINE_STRIP: the hub centre, then the deformed beam.

    At most MARKER_MAX_POINTS vertices along the beam, interpolated on fine
    grids (sim/description.drawn: the centre line the beam joints follow).
    (r0 + x, v) is the beam in the frame turning with the hub; rotating it
    by the hub angle puts it in the world frame.
    """
    x, v = description.drawn(x, v, points=MARKER_MAX_POINTS)   # as the beam joints see it
    template, offset = _marker_template(frame_id, len(x) + 1)
    data = bytearray(template)
    _STAMP.pack_into(data, 4, *_split(ns))
    points = np.frombuffer(data, dtype='<f8', count=3 * (len(x) + 1), offset=offset)
    points = points.reshape(-1, 3)
    c, s = math.cos(angle), math.sin(angle)
    radial = hub_radius + np.asarray(x, dtype=float)
    points[1:, 0] = c * radial - s * v
    points[1:, 1] = s * radial + c * v
    return bytes(data)


def diagnostic_status(name: str, level: int, message: str, values: dict) -> DiagnosticStatus:
    return DiagnosticStatus(
        level=level, name=name, message=message, hardware_id='flexbeam_sim',
        values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])


def diagnostics(ns: int, statuses) -> bytes:
    """Encode a diagnostic_msgs/DiagnosticArray (rare: through rclpy's serializer)."""
    msg = DiagnosticArray()
    msg.header.stamp.sec, msg.header.stamp.nanosec = _split(ns)
    msg.status = list(statuses)
    return serialize_exact(msg)


_U32 = struct.Struct('<I')
_DOUBLE = struct.Struct('<d')


def float64_value(data: bytes) -> float:
    """Decode a std_msgs/Float64 from its CDR bytes (a raw subscription's message)."""
    if data[:2] == _HEADER[:2] and len(data) >= 12:
        return _DOUBLE.unpack_from(data, 4)[0]
    from rclpy.serialization import deserialize_message     # another encoding: rclpy's way
    from std_msgs.msg import Float64
    return deserialize_message(data, Float64).data


def first_joint(data: bytes) -> tuple[float, float] | None:
    """
    Decode the first joint's position and velocity from a sensor_msgs/JointState's CDR bytes.

    None when either array is empty.  A controller needs the hub joint
    alone: rclpy's decoding of the whole message (the beam joints' names
    and values as Python objects) costs it several times the rest of its
    answer (docs/realtime.md).  Little-endian XCDR1, as `joint_state`
    writes it (alignment counted from the end of the 4-byte header); any
    other encoding goes through rclpy.
    """
    if data[:2] == _HEADER[:2]:
        try:
            return _first_joint(data)
        except struct.error:    # cut short: rclpy says what is wrong
            pass
    from rclpy.serialization import deserialize_message
    msg = deserialize_message(data, JointState)
    if len(msg.position) == 0 or len(msg.velocity) == 0:
        return None
    return msg.position[0], msg.velocity[0]


def _first_joint(data: bytes) -> tuple[float, float] | None:
    at = 8                  # after the stamp, counted from the end of the header

    def skip_string(at):
        at += -at % 4
        return at + 4 + _U32.unpack_from(data, 4 + at)[0]

    at = skip_string(at)    # header.frame_id
    at += -at % 4
    names = _U32.unpack_from(data, 4 + at)[0]
    at += 4
    for _ in range(names):
        at = skip_string(at)
    first = []
    for _ in range(2):      # position, velocity
        at += -at % 4
        count = _U32.unpack_from(data, 4 + at)[0]
        at += 4
        at += -at % 8
        if count == 0:
            return None
        first.append(_DOUBLE.unpack_from(data, 4 + at)[0])
        at += 8 * count
    return first[0], first[1]


# The encoder of each message type the outputs table (sim/outputs.py) names.
_ENCODERS = {
    'sensor_msgs/msg/JointState': lambda ns, values, frame_id: joint_state(ns, *values),
    'std_msgs/msg/Float64': lambda ns, values, frame_id: float64(*values),
    'rosgraph_msgs/msg/Clock': lambda ns, values, frame_id: clock(ns),
    'visualization_msgs/msg/Marker': lambda ns, values, frame_id: beam_marker(
        ns, frame_id, *values),
}


def encode(message: str, ns: int, values: tuple, frame_id: str) -> bytes:
    """Encode an output's values (sim/outputs.py) as its message type, stamped `ns`."""
    return _ENCODERS[message](ns, values, frame_id)
