"""The `sim` node's CDR encoders against rclpy's own serialization (the oracle)."""
import math

from builtin_interfaces.msg import Time
from flexbeam_sim.bag.writer import serialize_exact
from flexbeam_sim.nodes import messages
from flexbeam_sim.sim import description
from geometry_msgs.msg import Point
import numpy as np
import pytest
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from visualization_msgs.msg import Marker

RNG = np.random.default_rng(11)
STAMPS = [0, 1, 999_999_999, 1_000_000_000, 1_797_706_220_707_002_771, 2 ** 31 * 10 ** 9 - 1]
VALUES = [0.0, -0.0, 1.0, -3.25e-7, 6.02e23, math.inf, math.nan] + list(RNG.normal(size=5))


def _time(ns):
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def _same(a: float, b: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or a == b


def _encodes(data: bytes, msg) -> bool:
    """
    Tell whether data is msg in CDR: rclpy's length, and it decodes to msg.

    Decoded, not byte for byte, so that the check does not rest on
    serialize_exact's zeroing of the padding; float32 fields go through
    rclpy's serializer on both sides.
    """
    expected = serialize_exact(msg)
    return len(data) == len(expected) and \
        deserialize_message(data, type(msg)) == deserialize_message(expected, type(msg))


@pytest.mark.parametrize('value', VALUES)
def test_float64_is_rclpys_bytes(value):
    assert messages.float64(value) == serialize_exact(Float64(data=float(value)))
    assert _same(deserialize_message(messages.float64(value), Float64).data, value)


@pytest.mark.parametrize('ns', STAMPS)
def test_clock_is_rclpys_bytes(ns):
    assert messages.clock(ns) == serialize_exact(Clock(clock=_time(ns)))


@pytest.mark.parametrize('ns', STAMPS)
def test_joint_state_is_rclpys_bytes(ns):
    angle, rate, torque = RNG.normal(size=3)
    msg = JointState()
    msg.header.stamp = _time(ns)
    msg.name = ['hub']
    msg.position, msg.velocity, msg.effort = [angle], [rate], [torque]
    data = messages.joint_state(ns, angle, rate, torque)
    assert _encodes(data, msg)
    back = deserialize_message(data, JointState)
    assert (back.name, back.position[0], back.velocity[0], back.effort[0]) == \
        (['hub'], angle, rate, torque)


@pytest.mark.parametrize('segments', [1, 4, 10, 13, 40])
def test_joint_state_with_the_beam_joints_is_rclpys_bytes(segments):
    ns = STAMPS[3]
    angle, rate, torque = RNG.normal(size=3)
    positions, velocities = RNG.normal(size=(2, 2 * segments))
    msg = JointState()
    msg.header.stamp = _time(ns)
    msg.name = list(description.joint_names(segments))
    msg.position = [angle, *positions]
    msg.velocity = [rate, *velocities]
    msg.effort = [torque] + [0.0] * (2 * segments)      # passive joints: no actuator
    data = messages.joint_state(ns, angle, rate, torque, (positions, velocities))
    assert data == serialize_exact(msg)
    back = deserialize_message(data, JointState)
    assert back.name == msg.name and list(back.position) == list(msg.position)
    assert list(back.velocity) == list(msg.velocity) and back.effort[0] == torque


def _expected_marker(ns, frame_id, angle, hub_radius, x, v):
    """Build the marker as a message object, the plain way the node used to."""
    msg = Marker()
    msg.header.stamp = _time(ns)
    msg.header.frame_id = frame_id
    msg.ns, msg.id = 'beam', 0
    msg.type, msg.action = Marker.LINE_STRIP, Marker.ADD
    msg.pose.orientation.w = 1.0
    msg.scale.x = messages.MARKER_WIDTH
    msg.color = messages.MARKER_COLOR
    if len(x) > messages.MARKER_MAX_POINTS:
        drawn = np.linspace(x[0], x[-1], messages.MARKER_MAX_POINTS)
        x, v = drawn, np.interp(drawn, x, v)
    c, s = math.cos(angle), math.sin(angle)
    msg.points = [Point()] + [Point(x=float(c * (hub_radius + a) - s * b),
                                    y=float(s * (hub_radius + a) + c * b)) for a, b in zip(x, v)]
    return msg


@pytest.mark.parametrize('frame_id', ['world', 'w', 'base_link_with_a_long_name'])
@pytest.mark.parametrize('points', [6, 22, 41, 201])
def test_beam_marker_is_rclpys_bytes(frame_id, points):
    x = np.linspace(0.0, 0.762, points)
    v = 0.01 * np.sin(3.0 * x) + RNG.normal(scale=1e-4, size=points)
    for ns, angle in ((STAMPS[4], 0.7), (STAMPS[1], -2.9)):
        data = messages.beam_marker(ns, frame_id, angle, 0.05, x, v)
        expected = _expected_marker(ns, frame_id, angle, 0.05, x, v)
        back = deserialize_message(data, Marker)
        assert back.header.frame_id == frame_id
        assert len(back.points) == min(points, messages.MARKER_MAX_POINTS) + 1
        got = np.array([(p.x, p.y, p.z) for p in back.points])
        want = np.array([(p.x, p.y, p.z) for p in expected.points])
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-15)   # numpy vs scalar rounding
        expected.points = back.points
        assert _encodes(data, expected) and data == serialize_exact(expected)


def test_serialize_exact_zeroes_padding():
    msg = JointState()
    msg.header.frame_id = 'w'            # 2 bytes of string, then 2 of padding
    msg.name = ['hub']
    msg.position, msg.velocity, msg.effort = [1.0], [2.0], [3.0]
    data = serialize_exact(msg)
    assert data[4 + 14:4 + 16] == bytes(2)
    assert data == serialize_exact(msg) and deserialize_message(data, JointState) == msg


def test_encoders_write_what_serialize_exact_writes():
    msg = JointState()
    msg.header.stamp = _time(STAMPS[4])
    msg.name = ['hub']
    msg.position, msg.velocity, msg.effort = [0.25], [-1.5], [3e-3]
    assert messages.joint_state(STAMPS[4], 0.25, -1.5, 3e-3) == serialize_exact(msg)


def test_diagnostics_round_trip():
    status = messages.diagnostic_status('sim: clock', messages.WARN, 'behind', {'lag': 0.5})
    back = deserialize_message(messages.diagnostics(STAMPS[4], [status]),
                               messages.DiagnosticArray)
    assert back.header.stamp == _time(STAMPS[4])
    assert back.status[0].message == 'behind' and back.status[0].values[0].value == '0.5'


@pytest.mark.parametrize('value', VALUES)
def test_float64_value_reads_rclpys_bytes(value):
    assert _same(messages.float64_value(serialize_exact(Float64(data=value))), value)


def test_first_joint_reads_rclpys_bytes_of_every_shape():
    # frame ids and names of every length mod 4, empty and uneven arrays: the alignment cases
    rng = np.random.default_rng(5)
    for _ in range(400):
        n = int(rng.integers(0, 5))
        msg = JointState(name=['j' * int(rng.integers(0, 7)) for _ in range(n)],
                         position=list(rng.normal(size=int(rng.choice([0, 1, n, 3])))),
                         velocity=list(rng.normal(size=int(rng.choice([0, 1, n, 2])))),
                         effort=list(rng.normal(size=int(rng.choice([0, n])))))
        msg.header.frame_id = 'f' * int(rng.integers(0, 9))
        msg.header.stamp = _time(int(rng.choice(STAMPS)))
        expected = ((msg.position[0], msg.velocity[0])
                    if len(msg.position) and len(msg.velocity) else None)
        assert messages.first_joint(serialize_exact(msg)) == expected, msg


@pytest.mark.parametrize('segments', [0, 1, 10, description.MAX_SEGMENTS])
def test_first_joint_reads_the_nodes_joint_state(segments):
    beam = (RNG.normal(size=2 * segments), RNG.normal(size=2 * segments)) if segments else None
    data = messages.joint_state(STAMPS[4], 0.25, -1.5, 3e-3, beam)
    assert messages.first_joint(data) == (0.25, -1.5)
