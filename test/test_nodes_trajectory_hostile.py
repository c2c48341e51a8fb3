"""The trajectory node on allowed but hostile inputs: a clear refusal or a non-zero exit."""
import subprocess
import sys
import threading
import time
import tracemalloc

from flexbeam_sim.nodes.trajectory_node import EXIT_FAILED
from flexbeam_sim.nodes.trajectory_node import EXIT_REFUSED
from flexbeam_sim.nodes.trajectory_node import make_plan
from flexbeam_sim.nodes.trajectory_node import PARAMETERS
from flexbeam_sim.nodes.trajectory_node import TrajectoryNode
from flexbeam_sim.planning.planner import PlanError
import pytest
from rclpy.parameter import Parameter

DEFAULTS = {name: default for name, (default, _) in PARAMETERS.items()}


@pytest.fixture
def rig(make_sim):
    # a simulator paused at 0.01 s (it subscribes, publishes no /clock), running free
    return make_sim(real_time_factor=0.0, stop_time=0.01)


@pytest.mark.parametrize('changes, reason', [
    ({'k': 100000}, 'samples of its modal prediction'),
    ({'repeat': 1000, 'back_and_forth': True}, '1000 copies of'),
    ({'shape': 'smoothed', 'final_time': 3e4, 'ramp': 1e4, 'sample_period': 1e-5},
     'command points'),
])
def test_a_plan_too_large_is_refused_before_it_is_allocated(changes, reason):
    tracemalloc.start()
    try:
        with pytest.raises(PlanError, match=reason) as err:
            make_plan({**DEFAULTS, **changes})
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 50e6, f'{peak / 1e6:.0f} MB allocated before refusing'
    assert 'the longest is about' in str(err.value) or 'sample more coarsely' in str(err.value)


def test_start_delay_beyond_a_day_is_refused_not_overflowed(rig):
    node = TrajectoryNode(context=rig.context, namespace=rig.ns,
                          parameter_overrides=[Parameter('start_delay', value=1e9)])
    try:
        assert node.plan is None and 'start_delay' in node.refusal
        assert node.run(out=lambda text: None) == EXIT_REFUSED
    finally:
        node.destroy_node()


@pytest.mark.parametrize('name', ['/', 'a b', '1sim', '//sim'])
def test_an_invalid_simulator_name_is_a_clear_refusal(name):
    run = subprocess.run(
        [sys.executable, '-m', 'flexbeam_sim.nodes.trajectory_node', '--ros-args',
         '-p', f'simulator:={name}'], capture_output=True, text=True, timeout=60)
    assert run.returncode == EXIT_REFUSED, run.stderr
    assert 'not a valid node name' in run.stderr and 'Traceback' not in run.stderr


def run_in_thread(node, timeout):
    out = {}
    worker = threading.Thread(target=lambda: out.setdefault('status', node.run(out=print)),
                              daemon=True)
    worker.start()
    return worker, out


def test_a_mistyped_simulator_name_sends_nothing_and_fails(rig):
    node = TrajectoryNode(context=rig.context, namespace=rig.ns, parameter_overrides=[
        Parameter('simulator', value='simm'), Parameter('wait_timeout', value=1.0)])
    try:
        assert node.run(out=lambda text: None) == EXIT_FAILED
    finally:
        node.destroy_node()
    time.sleep(0.2)
    assert rig.node.engine.drive.mode == 'velocity' and rig.node.engine.drive.rate == 0.0


def test_with_sim_time_and_no_clock_the_stream_fails_instead_of_hanging(rig):
    # the rig's simulator is paused: it subscribes but publishes no /clock
    node = TrajectoryNode(context=rig.context, namespace=rig.ns, parameter_overrides=[
        Parameter('transport', value='stream'), Parameter('simulator', value=''),
        Parameter('use_sim_time', value=True), Parameter('wait_timeout', value=1.0)])
    try:
        worker, out = run_in_thread(node, 30.0)
        worker.join(15.0)
        assert not worker.is_alive(), 'the stream hangs on a stopped /clock'
        assert out['status'] == EXIT_FAILED
    finally:
        node.destroy_node()
