"""Building the `sim` node's output messages from plain numbers."""
from __future__ import annotations

import math

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from diagnostic_msgs.msg import DiagnosticStatus
from diagnostic_msgs.msg import KeyValue
from flexbeam_sim.sim.engine import HUB_JOINT
from geometry_msgs.msg import Point
import numpy as np
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import ColorRGBA
from std_msgs.msg import Float64
from visualization_msgs.msg import Marker

OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR

# Drawn width of the beam: its real thickness (under a millimetre) would be
# invisible next to a 0.76 m arm.
MARKER_WIDTH = 0.01
MARKER_COLOR = ColorRGBA(r=0.55, g=0.6, b=0.7, a=1.0)
# A drawing needs no more vertices than this to look smooth; a message Point
# per grid point would cost more than a model step on fine grids
# (docs/architecture.md has the figures).
MARKER_MAX_POINTS = 41


def stamp(ns: int) -> Time:
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def nanoseconds(t: Time) -> int:
    return t.sec * 1_000_000_000 + t.nanosec


def float64(value: float) -> Float64:
    return Float64(data=float(value))


def clock(t: Time) -> Clock:
    return Clock(clock=t)


def joint_state(t: Time, angle: float, rate: float, torque: float) -> JointState:
    msg = JointState()
    msg.header.stamp = t
    msg.name = [HUB_JOINT]
    msg.position = [float(angle)]
    msg.velocity = [float(rate)]
    msg.effort = [float(torque)]
    return msg


def beam_marker(t: Time, frame_id: str, angle: float, hub_radius: float,
                x: np.ndarray, v: np.ndarray) -> Marker:
    """
    Draw a LINE_STRIP from the hub centre along the hub radius and the deformed beam.

    At most MARKER_MAX_POINTS vertices along it, interpolated on fine grids.

    (r0 + x, v) is the beam in the frame turning with the hub; rotating it by
    the hub angle puts it in the world frame.
    """
    msg = Marker()
    msg.header.stamp = t
    msg.header.frame_id = frame_id
    msg.ns = 'beam'
    msg.id = 0
    msg.type = Marker.LINE_STRIP
    msg.action = Marker.ADD
    msg.pose.orientation.w = 1.0
    msg.scale.x = MARKER_WIDTH
    msg.color = MARKER_COLOR
    if len(x) > MARKER_MAX_POINTS:
        drawn = np.linspace(x[0], x[-1], MARKER_MAX_POINTS)
        x, v = drawn, np.interp(drawn, x, v)
    c, s = math.cos(angle), math.sin(angle)
    radial = hub_radius + x
    wx = (c * radial - s * v).tolist()
    wy = (s * radial + c * v).tolist()
    msg.points = [Point()] + [Point(x=a, y=b) for a, b in zip(wx, wy)]
    return msg


def diagnostic_status(name: str, level: int, message: str, values: dict) -> DiagnosticStatus:
    return DiagnosticStatus(
        level=level, name=name, message=message, hardware_id='flexbeam_sim',
        values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])


def diagnostics(t: Time, statuses) -> DiagnosticArray:
    msg = DiagnosticArray()
    msg.header.stamp = t
    msg.status = list(statuses)
    return msg
