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
from flexbeam_sim.sim.engine import HUB_JOINT
from geometry_msgs.msg import Point
import numpy as np
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker

OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR

# Drawn width of the beam: its real thickness (under a millimetre) would be
# invisible next to a 0.76 m arm.
MARKER_WIDTH = 0.01
MARKER_COLOR = ColorRGBA(r=0.55, g=0.6, b=0.7, a=1.0)
# A drawing needs no more vertices than this to look smooth (the marker's
# cost grows with them; docs/architecture.md).
MARKER_MAX_POINTS = 41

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


def joint_state(ns: int, angle: float, rate: float, torque: float) -> bytes:
    """Encode a sensor_msgs/JointState of the hub joint (effort = hub torque)."""
    sec, nanosec = _split(ns)
    return _JOINT_STATE.pack(_HEADER, sec, nanosec, 1, 1, len(_NAME), _NAME,
                             1, angle, 1, rate, 1, torque)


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
    grids.  (r0 + x, v) is the beam in the frame turning with the hub;
    rotating it by the hub angle puts it in the world frame.
    """
    if len(x) > MARKER_MAX_POINTS:
        drawn = np.linspace(x[0], x[-1], MARKER_MAX_POINTS)
        x, v = drawn, np.interp(drawn, x, v)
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
