"""
A command's cost is bounded before it is decoded (issue 28, item 6), over real DDS.

A 200 000-point JointTrajectory (6.4 MB) took the node seconds to decode
(rclpy builds a Python object per point) before it was even checked.  Its
bytes are now refused by their count, with the reason, and the node keeps
stepping and publishing while it arrives.
"""
import struct

from ros_harness import wait_for


def trajectory_bytes(points):
    """Return the CDR bytes of a one-joint JointTrajectory of identical points, built fast."""
    out = bytearray(bytes.fromhex('00010000') + bytes(8) + struct.pack('<I', 1) + bytes(4)
                    + struct.pack('<I', 1) + struct.pack('<I', 4) + b'hub\x00'
                    + struct.pack('<I', points))
    tail = struct.pack('<d', 0.0) + bytes(12) + struct.pack('<Ii', 1, 0)
    padded, packed = struct.pack('<I', 1) + bytes(4) + tail, struct.pack('<I', 1) + tail
    for _ in range(points):
        out += padded if len(out) % 8 else packed     # the double 8-aligned after the header
    return bytes(out)


def test_a_huge_trajectory_is_refused_by_its_size_while_the_node_steps_on(make_sim):
    from rclpy.serialization import deserialize_message
    from trajectory_msgs.msg import JointTrajectory
    small = deserialize_message(trajectory_bytes(3), JointTrajectory)
    assert len(small.points) == 3 and small.joint_names == ['hub']
    sim = make_sim(real_time_factor=1.0, stop_time=0.0)
    wait_for(lambda: len(sim.joint_states) > 10, what='joint states')
    data = trajectory_bytes(200_000)
    sim.trajectory.publish(data)            # rclpy publishes serialized bytes as they are
    sim.wait_commands(refused=1)
    reason = sim.node.engine.last_refusal
    assert f'{len(data)} bytes, more than' in reason, reason
    before = len(sim.joint_states)
    wait_for(lambda: len(sim.joint_states) > before + 20, what='the node stepping on')
    assert sim.node.engine.drive.mode == 'velocity'
