"""The trajectory node on allowed but hostile inputs: a clear refusal or a non-zero exit."""
import os
from pathlib import Path
import signal
import subprocess
import sys
import threading
import time
import tracemalloc

from flexbeam_sim.nodes.trajectory_node import EXIT_FAILED
from flexbeam_sim.nodes.trajectory_node import EXIT_REFUSED
from flexbeam_sim.nodes.trajectory_node import LOST_SUBSCRIBER_GRACE
from flexbeam_sim.nodes.trajectory_node import make_plan
from flexbeam_sim.nodes.trajectory_node import PARAMETERS
from flexbeam_sim.nodes.trajectory_node import TrajectoryNode
from flexbeam_sim.nodes.trajectory_node import UNACKNOWLEDGED_GRACE
from flexbeam_sim.planning.planner import PlanError
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from ros_harness import Spinner
from ros_harness import unique_namespace
from ros_harness import wait_for
from std_msgs.msg import Float64

REPO = Path(__file__).resolve().parents[1]
HANG_GUARD = 60.0    # wall s after which a run that should end is taken to hang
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


def run_in_thread(node):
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
    assert rig.commands_so_far() == (0, 0)
    assert rig.node.engine.drive.mode == 'velocity' and rig.node.engine.drive.rate == 0.0


def test_with_sim_time_and_no_clock_the_stream_fails_instead_of_hanging(rig):
    # the rig's simulator is paused: it subscribes but publishes no /clock
    node = TrajectoryNode(context=rig.context, namespace=rig.ns, parameter_overrides=[
        Parameter('transport', value='stream'), Parameter('simulator', value=''),
        Parameter('use_sim_time', value=True), Parameter('wait_timeout', value=1.0)])
    try:
        worker, out = run_in_thread(node)
        # a guard against hanging forever, not a speed bound: the stopped /clock is given
        # wait_timeout = 1 s, and the plan is printed without planning anything again
        worker.join(HANG_GUARD)
        assert not worker.is_alive(), 'the stream hangs on a stopped /clock'
        assert out['status'] == EXIT_FAILED
    finally:
        node.destroy_node()


def _start(args, domain, **popen):
    env = {**os.environ, 'ROS_DOMAIN_ID': str(domain),
           'PYTHONPATH': os.pathsep.join([str(REPO), os.environ.get('PYTHONPATH', '')])}
    return subprocess.Popen([sys.executable, '-m', *args], env=env, cwd=REPO,
                            start_new_session=True, **popen)


def _kill(process):
    if process.poll() is None:
        os.killpg(process.pid, signal.SIGKILL)
    process.wait()


UNACKNOWLEDGED = 'acknowledged none of the commands'
# what a trajectory node that did not discover the simulator in time says, nothing sent
NOT_DISCOVERED = ('did not answer within', 'did not send its parameters within',
                  'no /clock within', 'is the simulator running in this namespace')


@pytest.mark.slow
@pytest.mark.parametrize('sim_time, wait_timeout, causes', [
    (False, 30.0, (UNACKNOWLEDGED,)),
    # the stream's timer stops with /clock: wait_timeout later /clock is the cause,
    # unless commands sent just before the kill went unacknowledged first
    (True, 3.0, ('/clock has not moved', UNACKNOWLEDGED)),
])
def test_a_simulator_killed_mid_stream_ends_the_stream_with_exit_1(ros, tmp_path, sim_time,
                                                                   wait_timeout, causes):
    # Both nodes as processes of their own on a domain of their own; the test
    # listens to the stream, kills the simulator (SIGKILL: no goodbye on the
    # graph, DDS lists its subscription for 20 s more) once commands flow, and
    # times the trajectory node's exit.
    context, domain = ros
    ns = unique_namespace('dead')
    commands = []
    probe = Node('probe', context=context, namespace=ns)
    probe.create_subscription(Float64, 'hub/cmd_velocity', lambda m: commands.append(m.data),
                              1000)
    spinner = Spinner(context, probe)
    sim = _start(['flexbeam_sim.nodes.sim_node', '--ros-args', '-r', f'__ns:={ns}',
                  '-p', 'real_time_factor:=1.0'], domain,
                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    streamer = None
    log = tmp_path / 'trajectory.log'
    try:
        wait_for(lambda: probe.count_publishers(f'{ns}/joint_states') > 0, timeout=60,
                 what='the simulator')
        # the short wait_timeout also bounds the new process's discovery of the simulator:
        # one that missed it exits having sent nothing, and is started again
        for _ in range(3):
            with open(log, 'w') as out:
                streamer = _start(['flexbeam_sim.nodes.trajectory_node', '--ros-args', '-r',
                                   f'__ns:={ns}', '-p', 'transport:=stream',
                                   '-p', 'final_time:=20.0', '-p', f'wait_timeout:={wait_timeout}',
                                   '-p', f'use_sim_time:={str(sim_time).lower()}'],
                                  domain, stdout=out, stderr=subprocess.STDOUT, text=True)
            wait_for(lambda: sum(1 for c in commands if c != 0.0) > 20
                     or streamer.poll() is not None, timeout=120, what='the maneuver streaming')
            if streamer.poll() is None or not any(miss in log.read_text()
                                                  for miss in NOT_DISCOVERED):
                break
        assert streamer.poll() is None, f'it ended before the kill:\n{log.read_text()}'
        _kill(sim)
        killed, before = time.monotonic(), len(commands)
        status = streamer.wait(timeout=HANG_GUARD)
        took = time.monotonic() - killed
        after = len(commands) - before
    finally:
        if streamer is not None:
            _kill(streamer)
        _kill(sim)
        spinner.stop()
        probe.destroy_node()
    text = log.read_text()
    assert status == EXIT_FAILED, text
    assert 'streaming stopped' in text and any(c in text for c in causes), text
    assert 'the maneuver is incomplete' in text
    # counted in the stream's own periods, not timed: it stopped within the graces after the
    # kill (its timer stops with /clock), long before the maneuver's end
    rate = DEFAULTS['stream_rate']
    bound = (UNACKNOWLEDGED_GRACE + LOST_SUBSCRIBER_GRACE) * rate
    assert 20.0 * rate - before > 2 * bound
    assert after <= bound, f'the stream sent {after} commands after the simulator died'
    said = next(line for line in text.splitlines() if 'streaming stopped' in line)
    print(f'\nexit {status} {took:.2f} s and {after} commands after SIGKILL: {said}')


@pytest.mark.parametrize('angle', ['1e-300', '5e-324'])
def test_a_vanishing_angle_is_a_clear_refusal(angle):
    # issue 28 item 10: angle:=1e-300 gave a ZeroDivisionError traceback (the rate squared
    # underflowed when the plan was made for the simulator's model)
    run = subprocess.run(
        [sys.executable, '-m', 'flexbeam_sim.nodes.trajectory_node', '--ros-args',
         '-p', f'angle:={angle}'], capture_output=True, text=True, timeout=60)
    assert run.returncode == EXIT_REFUSED, run.stderr
    assert 'angle' in run.stderr and 'Traceback' not in run.stderr


def test_a_vanishing_angle_is_refused_for_the_simulators_model_too():
    # where the traceback came from: the plan for the model the simulator runs
    for changes in ({}, {'grid_points': 20, 'time_step': 1e-3, 'method': 'hermite'},
                    {'grid_points': 20, 'time_step': 1e-3, 'method': 'fd-staggered'}):
        with pytest.raises(PlanError, match='angle must be at least'):
            make_plan({**DEFAULTS, **changes, 'angle': 1e-300})


def test_the_softening_of_a_slow_pulse_is_the_quadratic_laws():
    # a rate whose square underflows (or rounds away the frequency's change) still gives the
    # small-rate coefficient, as a rate just slow enough for the quadratic law does
    from flexbeam_sim.model.scene import load_scene
    from flexbeam_sim.planning import planner
    from flexbeam_sim.planning.sensitivity import _softening
    scene = load_scene('scenes/thesis.yaml')
    model = planner.PlanningModel(scene.beam, 20, 'hermite', 1e-3,
                                  scene.undamped().compiled_effects())
    w = planner.frequency_at_spin(model, 1, 0.0)
    slow = _softening(model, 1, 1e-2 * w)
    for rate in (1e-4 * w, 1e-12 * w, 1e-300):
        assert _softening(model, 1, rate) == pytest.approx(slow, rel=1e-3)
