"""
The `trajectory` node end to end: it plans, the `sim` node executes, over DDS.

The simulator runs as fast as it can on its own clock (real_time_factor 0),
paused at SENT (one publish period after HOLD, where it shows the trajectory
node the hub's angle) until the trajectory has arrived, then released to run past
the maneuver.  The vibration left after the maneuver is measured the way an
outside observer could: the published beam/marker points are rotated back
into the hub frame, projected on a cantilever mode, and the projection's
free oscillation after the stop is fitted by sinusoids at the simulator's
own frequencies.
"""
import math
import subprocess
import sys

from flexbeam_sim.model import methods
from flexbeam_sim.model.modal import cantilever_roots
from flexbeam_sim.model.modal import mode_shape
from flexbeam_sim.model.params import load_beam
from flexbeam_sim.nodes.trajectory_node import EXIT_FAILED
from flexbeam_sim.nodes.trajectory_node import EXIT_OK
from flexbeam_sim.nodes.trajectory_node import EXIT_REFUSED
from flexbeam_sim.nodes.trajectory_node import TrajectoryNode
from flexbeam_sim.paths import default_beam_file
from flexbeam_sim.planning import planner
import numpy as np
import pytest
from rclpy.parameter import Parameter
from ros_harness import HOLD
from ros_harness import stamp_s
from ros_harness import wait_for
from work_count import calls_of

BEAM = load_beam(default_beam_file())
SETTLE = 3.0         # s of free vibration observed after the maneuver
GRID = {'grid_points': 20, 'method': 'hermite', 'time_step': 1e-3}   # the simulator's defaults
SENT = HOLD + 0.01   # s: the trajectory starts there (ros_harness.SimHarness.show_state_to)


def send(sim, **params):
    """Run the trajectory node beside `sim`; (exit status, its plan, printed text)."""
    printed = []
    node = TrajectoryNode(context=sim.context, namespace=sim.ns, parameter_overrides=[
        Parameter(n, value=v) for n, v in params.items()])
    try:
        assert sim.show_state_to(node) == pytest.approx(SENT)
        status = node.run(out=printed.append)
    finally:
        node.destroy_node()
    return status, node.plan, '\n'.join(printed)


def run_maneuver(sim, **params):
    """Plan and send a maneuver, run the simulator past it and the settling time."""
    status, plan, text = send(sim, **params)
    assert status == EXIT_OK, text
    wait_for(lambda: sim.node.engine.drive.mode == 'trajectory', what='the trajectory to arrive')
    assert sim.node.simulation_time == pytest.approx(SENT)
    end = math.ceil((SENT + plan.duration + SETTLE) * 100.0) / 100.0   # on a publication
    sim.node.set_parameters([Parameter('stop_time', value=end)])
    wait_for(lambda: sim.joint_states and stamp_s(sim.joint_states[-1]) >= end - 1e-6,
             what='the simulator to run past the maneuver')
    assert sim.node.engine.fault is None
    assert sim.joint_states[-1].position[0] == pytest.approx(plan.angle, abs=1e-9)
    return plan, text


@pytest.fixture
def rig(make_sim):
    """Make a simulator as the trajectory node expects it by default."""
    return lambda: make_sim(publish_rate=100.0, marker_rate=100.0, diagnostics_period=0.2)


def hub_frame_shape(marker):
    """(x, v) in metres from the clamp, in the frame turning with the hub, from a marker."""
    points = np.array([(p.x, p.y) for p in marker.points[1:]])     # [0] is the hub axis
    angle = math.atan2(points[0, 1], points[0, 0])   # the clamp lies on the hub radius
    c, s = math.cos(angle), math.sin(angle)
    radial = c * points[:, 0] + s * points[:, 1]
    return radial - BEAM.hub_radius, -s * points[:, 0] + c * points[:, 1]


def free_vibration_amplitude(rig, start, mode, fit_modes=3):
    """Amplitude (tip, m) of `mode` in the beam's motion after simulation time `start`."""
    beta = cantilever_roots(fit_modes)
    times, coordinates = [], []
    for marker in rig.markers:
        t = stamp_s(marker)
        if t > start:
            x, v = hub_frame_shape(marker)
            shape = mode_shape(beta[mode - 1:mode], x / BEAM.length)[0]
            coordinates.append(np.trapezoid(v / BEAM.length * shape, x / BEAM.length))
            times.append(t)
    t, q = np.array(times) - start, np.array(coordinates)
    assert len(t) > 100
    grid_model = rig.node.engine.plant.model
    w = methods.fd_modes(grid_model, fit_modes)[0] / BEAM.time_scale      # rad/s of the simulator
    columns = [np.ones_like(t)] + [f(wn * t) for wn in w for f in (np.cos, np.sin)]
    coef, *_ = np.linalg.lstsq(np.column_stack(columns), q, rcond=None)
    a, b = coef[1 + 2 * (mode - 1): 3 + 2 * (mode - 1)]
    return 2.0 * BEAM.length * math.hypot(a, b)


def quarter_period_off(plan, mode):
    """Return te of a pulse through the same angle, a quarter period off the cancelling one."""
    kappa = math.sqrt((2 * math.pi * plan.mode_frequencies[mode - 1]) ** 2 - plan.rate ** 2)
    return plan.final_time + 0.5 * math.pi / kappa


RESULTS = {}


@pytest.mark.slow
def test_thesis_maneuver_leaves_first_mode_at_rest(rig):
    thesis = {'angle': math.pi / 2, 'mode': 1, 'k': 6}
    on_grid = rig()
    # by default the node asks the simulator for its model and plans for it
    plan, text = run_maneuver(on_grid, **thesis)
    assert "planned on the simulator's grid (N = 20, method hermite, time step 1 ms)" in text
    assert 'te = 4.98' in text and 'mode 1 (1.2057 Hz)' in text
    cancelled = free_vibration_amplitude(on_grid, SENT + plan.duration + 0.02, 1)

    exact = rig()
    exact_plan, text = run_maneuver(exact, **thesis, simulator='')
    assert 'te = 4.98' in text
    exact_left = free_vibration_amplitude(exact, SENT + exact_plan.duration + 0.02, 1)

    missed = rig()
    missed_plan, _ = run_maneuver(missed, angle=math.pi / 2,
                                  final_time=quarter_period_off(plan, 1))
    reference = free_vibration_amplitude(missed, SENT + missed_plan.duration + 0.02, 1)
    RESULTS['mode 1'] = (cancelled / reference, exact_left / reference, reference)
    print(f'\nmode 1 left, relative to a pulse a quarter period off ({reference:.3e} m): '
          f'planned on the grid {cancelled / reference:.2e}, '
          f'on the exact beam {exact_left / reference:.2e}')
    assert cancelled < 0.02 * reference
    assert cancelled < 1e-3 * reference          # in fact: measured about 1e-4
    # the Hermite grid's first mode is within 1e-6 of the exact one: its te works there too
    assert exact_left < 0.06 * reference
    assert reference > 0.2 * missed_plan.residual[0]


@pytest.mark.slow
def test_mode_two_cancelled(rig):
    case = dict(angle=math.pi / 2, mode=2, k=50, **GRID)
    cancelling = rig()
    plan, text = run_maneuver(cancelling, **case)
    assert 'designed to leave mode 2' in text
    cancelled = free_vibration_amplitude(cancelling, SENT + plan.duration + 0.02, 2)
    missed = rig()
    missed_plan, _ = run_maneuver(missed, angle=math.pi / 2,
                                  final_time=quarter_period_off(plan, 2), **GRID)
    reference = free_vibration_amplitude(missed, SENT + missed_plan.duration + 0.02, 2)
    RESULTS['mode 2'] = (cancelled / reference, reference)
    print(f'\nmode 2 left, relative to a pulse a quarter period off ({reference:.3e} m): '
          f'{cancelled / reference:.2e}')
    assert cancelled < 0.02 * reference


def test_refused_plans_send_nothing(rig):
    r = rig()
    for params, reason in [
            ({'angle': -1.0}, 'angle must be a positive'),
            ({'angle': math.pi / 2, 'final_time': 0.5}, 'beyond the 10%'),
            ({'angle': math.pi / 2, 'rate': 8.0}, 'at or above the first natural frequency'),
            ({'angle': math.pi / 2, 'mode': 2, 'k': 1}, 'choose a larger k')]:
        node = TrajectoryNode(context=r.context, namespace=r.ns, parameter_overrides=[
            Parameter(n, value=v) for n, v in params.items()])
        try:
            assert node.plan is None and reason in node.refusal
            assert node.run(out=lambda text: pytest.fail('printed a plan')) == EXIT_REFUSED
        finally:
            node.destroy_node()
    assert r.commands_so_far() == (0, 0)
    assert r.node.engine.drive.mode == 'velocity' and r.node.engine.drive.rate == 0.0


def test_the_plan_goes_out_without_comparing_every_shape_unless_asked(ros):
    # the comparison plans every shape again: seconds before anything is sent
    context, _ = ros
    for asked, plans in ((False, 0), (True, len(planner.SHAPES))):
        printed = []
        node = TrajectoryNode(context=context, namespace='/compare', parameter_overrides=[
            Parameter('simulator', value=''), Parameter('dry_run', value=True),
            Parameter('compare_shapes', value=asked)])
        try:
            made, status = calls_of(planner.plan_maneuver, lambda: node.run(out=printed.append))
        finally:
            node.destroy_node()
        assert status == EXIT_OK
        assert made == plans, (asked, made)
        assert printed[0].startswith(node.plan.describe())
        assert ('robustness to a frequency error' in printed[0]) == asked


def _run_together(commands, timeout=60):
    """Run commands at once; their CompletedProcesses (text stdout, stderr), in order."""
    processes = [subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                  text=True) for command in commands]
    try:
        outputs = [p.communicate(timeout=timeout) for p in processes]
        return [subprocess.CompletedProcess(p.args, p.returncode, *out)
                for p, out in zip(processes, outputs)]
    finally:
        for p in processes:
            if p.poll() is None:
                p.kill()
                p.communicate()


def test_entry_point_exit_status_and_reason():
    node = [sys.executable, '-m', 'flexbeam_sim.nodes.trajectory_node']
    # independent runs, at once (the ROS domain of this process has no simulator)
    run, dry, alone, bogus = _run_together([
        [*node, '--ros-args', '-p', 'angle:=1.5708', '-p', 'final_time:=0.5'],
        [*node, '--ros-args', '-p', 'dry_run:=true', '-p', "simulator:=''"],
        [*node, '--ros-args', '-p', 'dry_run:=true', '-p', 'wait_timeout:=0.5',
         '-r', '__ns:=/nobody_here'],
        [*node, '--bogus-flag']])
    assert run.returncode == EXIT_REFUSED
    assert 'refused' in run.stderr and 'beyond the 10%' in run.stderr
    assert dry.returncode == EXIT_OK, dry.stderr
    assert 'te = 4.980684 s' in dry.stdout and 'mode 1 (1.2057 Hz)' in dry.stdout
    # a dry run asks the simulator as a real run does; without one it fails and says what to do
    assert alone.returncode == EXIT_FAILED
    assert 'did not answer' in alone.stderr and "simulator:=''" in alone.stderr
    assert 'te =' not in alone.stdout
    assert bogus.returncode == 2 and 'unrecognized arguments: --bogus-flag' in bogus.stderr
