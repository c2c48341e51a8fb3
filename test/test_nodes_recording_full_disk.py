"""A full disk stops the recording, not the simulation (ENOSPC from /dev/full under the file)."""
import os
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
from diagnostic_msgs.msg import DiagnosticStatus
from flexbeam_sim.bag.reader import open_bag
from flexbeam_sim.bag.recover import recover
from flexbeam_sim.nodes.sim_node import SimNode
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosbags.highlevel import AnyReader
from sensor_msgs.msg import JointState


def wait_for(predicate, timeout, what):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return
        time.sleep(0.01)
    raise AssertionError(f'timed out waiting for {what}')


def descriptor_of(path):
    """Give the descriptor this process has `path` open through (Linux /proc), not the writer's."""
    target = os.path.realpath(path)
    for fd in os.listdir('/proc/self/fd'):
        try:
            if os.readlink(f'/proc/self/fd/{fd}') == target:
                return int(fd)
        except OSError:      # the listing's own descriptor, closed by now
            continue
    raise AssertionError(f'{path} is not open in this process')


def test_enospc_stops_the_recording_and_the_simulation_goes_on(tmp_path, ros):
    path = tmp_path / 'run.mcap'
    context, _ = ros
    ns = f'/full{os.getpid()}'
    sim = SimNode(context=context, namespace=ns, parameter_overrides=[
        Parameter('record', value=str(path)), Parameter('diagnostics_period', value=0.1)])
    probe = Node('probe', context=context, namespace=ns)
    states, diagnostics = [], []
    probe.create_subscription(JointState, 'joint_states', states.append, 1000)
    probe.create_subscription(DiagnosticArray, '/diagnostics', diagnostics.append, 1000)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(sim)
    executor.add_node(probe)
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()
    try:
        wait_for(lambda: len(states) > 50, 30.0, 'the first outputs')
        sim.recording.recorder.flush()
        full = os.open('/dev/full', os.O_WRONLY)
        os.dup2(full, descriptor_of(path))   # every write now: ENOSPC
        os.close(full)

        def recording_error():
            return any(s.name.endswith('recording') and s.level == DiagnosticStatus.ERROR
                       and 'No space left on device' in s.message
                       for d in diagnostics for s in d.status)
        wait_for(recording_error, 30.0, 'an ERROR on the recording in diagnostics')
        before = len(states)
        wait_for(lambda: len(states) > before + 50, 30.0, 'outputs after the disk filled')
        assert sim.engine.fault is None and thread.is_alive()
        assert sim.recording.closed and 'No space left' in sim.recording.failure
    finally:
        executor.shutdown()
        thread.join(timeout=5.0)
        sim.destroy_node()
        probe.destroy_node()
    kept = open_bag(path).contents
    assert kept.truncated and kept.message_count > 0
    out = tmp_path / 'recovered.mcap'
    assert recover(path, out).messages == kept.message_count
    with AnyReader([out]) as reader:
        assert sum(1 for _ in reader.messages()) == kept.message_count
