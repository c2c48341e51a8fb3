"""
A model change at run time over real rclpy and DDS: built beside the running model.

The rules are in flexbeam_sim/sim/rebuild.py: the parameter callback only
checks; the running model steps, publishes and takes commands while a worker
builds the new one; the swap happens between steps (in lockstep between
periods); a failed build keeps the model and sets the parameters back; a
recording holds the swap's instant, and resimulates exactly.
"""
import threading

from diagnostic_msgs.msg import DiagnosticStatus
from flexbeam_sim.bag.reader import open_bag
from flexbeam_sim.nodes import replay_node
from flexbeam_sim.sim import rebuild
import pytest
from ros_harness import SimHarness
from ros_harness import stamp_s
from ros_harness import wait_for
from std_msgs.msg import Float64


def test_a_grid_of_2000_is_built_while_the_running_model_steps_publishes_and_takes_commands(
        make_sim):
    # The real build, held at its end until the test has looked at the running
    # model meanwhile: a fast build would otherwise leave nothing to look at.
    release, builders = threading.Event(), []

    def held_build(settings):
        builders.append(threading.current_thread().name)
        built = rebuild.build(settings)
        assert release.wait(60.0), 'the test never let the build finish'
        return built
    sim = make_sim(real_time_factor=1.0, stop_time=0.0, publish_rate=100.0,
                   diagnostics_period=0.1, rebuilder=rebuild.Rebuilder(build=held_build))
    node = sim.node
    wait_for(lambda: len(sim.tips) > 20, what='tip/deflection at real time')
    try:
        # the build is held until released: the set answered without waiting for it
        (result,) = sim.set_params(grid_points=2000)
        assert result.successful, result.reason
        # the callback did not build it: the running model is still the old one
        assert node.engine.plant.grid_points == 20 and node.simulator.rebuilder.wanted is not None
        assert node.get_parameter('grid_points').value == 2000
        sim.cmd_velocity.publish(Float64(data=0.3))
        wait_for(lambda: node.engine.accepted == 1, what='the command taken during the build')
        assert node.engine.plant.grid_points == 20, 'the command waited for the build'
        assert node.engine.drive.rate == 0.3
        wait_for(lambda: 'rebuilding: N = 2000, method hermite' in sim.status('model').message,
                 what='diagnostics saying it rebuilds')
        assert sim.status('model').level == DiagnosticStatus.OK
        assert sim.value('clock', 'grid points') == '20'     # what runs, meanwhile
        count = len(sim.tips)
        wait_for(lambda: len(sim.tips) > count + 5, what='tip/deflection during the build')
        assert node.engine.plant.grid_points == 20
        release.set()
        wait_for(lambda: node.engine.plant.grid_points == 2000, timeout=120,
                 what='the new model taking over')
        count = len(sim.tips)
        wait_for(lambda: len(sim.tips) > count + 5, what='tip/deflection from the new model')
    finally:
        release.set()       # a failure above does not leave the worker held
    # built once, by the worker: neither the step loop nor the executor built anything
    assert builders == ['flexbeam-rebuild']
    wait_for(lambda: sim.value('clock', 'grid points') == '2000', what='diagnostics: N = 2000')
    wait_for(lambda: 'rebuilding' not in sim.status('model').message, what='the rebuild done')
    with node.lock:    # between steps: a step in progress has moved the angle, not yet its past
        assert node.engine.drive.rate == 0.3 and node.engine.plant.hub_rate == pytest.approx(0.3)
    # the pace is reported as it is: 1000x at N = 2000 is beyond any machine
    (result,) = sim.set_params(real_time_factor=1000.0)
    assert result.successful, result.reason
    wait_for(lambda: sim.status('clock').level == DiagnosticStatus.WARN
             and 'behind real time' in sim.status('clock').message,
             what='the clock status to say it is behind')


def test_a_wrong_model_change_is_still_refused_at_once_with_the_reason(make_sim):
    sim = make_sim(publish_rate=100.0)
    node = sim.node

    def refused(says, **change):
        # refused by the parameter callback's cheap check (its work is counted in
        # test_sim_rebuild.py), so at once: nothing is built for it (below)
        result = sim.set_params_atomically(**change)
        assert not result.successful, change
        assert says in result.reason, (change, result.reason)

    refused('even N', method='thesis', grid_points=999)
    refused('simple flexure only', scene='scenes/coupled.yaml', method='thesis')
    refused('staggered grid', scene='scenes/coupled.yaml', method='fd-ghost')
    refused('sensors.rate', scene='scenes/noisy_sensors.yaml', time_step=0.05)
    refused('not a regular file', scene='/dev/zero')
    refused('bogus', method='bogus', grid_points=2000)
    assert node.simulator.rebuilder.wanted is None
    assert node.get_parameter('method').value == 'hermite'
    assert node.get_parameter('grid_points').value == 20
    # while a valid change is built, the next is judged against the model it will bring
    assert sim.set_params_atomically(scene='scenes/coupled.yaml', grid_points=400).successful
    refused('simple flexure only', method='thesis')
    (result,) = sim.set_params(method='fd-ghost')
    assert not result.successful and 'staggered grid' in result.reason
    wait_for(lambda: node.engine.plant.grid_points == 400, timeout=60, what='the valid change')
    assert node.engine.plant.scene.name == 'coupled' and node.engine.plant.method == 'hermite'


@pytest.mark.slow
def test_a_failed_build_keeps_the_model_reports_error_and_sets_the_parameters_back(make_sim):
    # No candidate meets 1e-9: the pick (4 to 50 s of eigenproblems here) fails in the worker.
    sim = make_sim(publish_rate=100.0, diagnostics_period=0.1)
    (result,) = sim.set_params(accuracy_target=1e-9)
    assert result.successful, result.reason
    wait_for(lambda: sim.status('model').level == DiagnosticStatus.ERROR, timeout=300,
             what='the failed build reported')
    message = sim.status('model').message
    assert 'the model change failed, the running model goes on' in message
    assert 'no candidate reaches 1e-09' in message
    wait_for(lambda: sim.node.get_parameter('accuracy_target').value == 0.0,
             what='accuracy_target set back')
    assert sim.node.engine.plant.grid_points == 20 and sim.node.engine.fault is None
    assert sim.value('model', 'validity') == 'valid'
    last = sim.run_until(0.1)       # it runs on
    assert stamp_s(last) == pytest.approx(0.1)
    # the next model change clears the error
    (result,) = sim.set_params(grid_points=30)
    assert result.successful
    wait_for(lambda: sim.status('model').level == DiagnosticStatus.OK
             and sim.value('clock', 'grid points') == '30', what='the next change built')


def test_lockstep_waits_for_the_build_and_swaps_between_periods(make_sim):
    # the build held until the test has seen the period wait: a quick one could end
    # before the command that releases the period arrives
    release = threading.Event()

    def held_build(settings):
        built = rebuild.build(settings)
        assert release.wait(60.0), 'the test never let the build finish'
        return built
    sim = make_sim(lockstep=True, stop_time=0.0, publish_rate=100.0, diagnostics_period=0.05,
                   rebuilder=rebuild.Rebuilder(build=held_build))
    node = sim.node
    wait_for(lambda: sim.value('clock', 'model steps') == '0' and node.simulator.awaiting,
             what='lockstep waiting for the first command')
    for k in range(1, 4):
        sim.cmd_velocity.publish(Float64(data=0.1))
        wait_for(lambda: node.simulation_time >= 0.01 * k - 1e-9 and node.simulator.awaiting,
                 what=f'period {k}')
    boundary = node.simulation_time
    (result,) = sim.set_params(grid_points=2000)
    assert result.successful
    sim.cmd_velocity.publish(Float64(data=0.1))     # the next period must wait for the build

    try:
        wait_for(lambda: sim.status('clock').message == 'lockstep: waiting for the model rebuild',
                 what='the period held for the build')
        assert node.simulation_time == boundary and node.engine.plant.grid_points == 20
    finally:
        release.set()
    wait_for(lambda: node.engine.plant.grid_points == 2000, timeout=120, what='the swap')
    wait_for(lambda: node.simulator.awaiting and node.simulation_time > boundary,
             what='the held period')
    assert node.engine.offset == boundary     # swapped at the boundary the change came at
    assert node.simulation_time == pytest.approx(boundary + 0.01)
    assert node.engine.accepted == 4


def test_a_recording_with_a_run_time_grid_change_resimulates_exactly(tmp_path):
    path = tmp_path / 'rebuild.mcap'
    # run free while the new model is built: it takes over wherever its build ends, held
    # here until the run is under way (a quick build could end before the first step)
    release = threading.Event()

    def held_build(settings):
        built = rebuild.build(settings)
        assert release.wait(60.0), 'the test never let the build finish'
        return built
    sim = SimHarness(record=str(path), publish_rate=100.0, marker_rate=0.0,
                     rebuilder=rebuild.Rebuilder(build=held_build))
    try:
        sim.cmd_velocity.publish(Float64(data=0.3))
        sim.wait_commands(accepted=1)
        assert sim.set_params_atomically(stop_time=8.0, grid_points=60).successful
        try:
            wait_for(lambda: sim.node.simulation_time > 0.1, what='the run under way')
        finally:
            release.set()
        wait_for(lambda: sim.node.engine.plant.grid_points == 60, timeout=60, what='the swap')
        took_over_at = sim.node.engine.offset
        sim.cmd_velocity.publish(Float64(data=0.1))
        sim.wait_commands(accepted=2)
        wait_for(lambda: sim.joint_states and stamp_s(sim.joint_states[-1]) >= 8.0 - 1e-9,
                 timeout=120, what='the run to 8 s')
    finally:
        sim.close()
    assert 0.01 < took_over_at < 8.0, took_over_at
    bag = open_bag(path)
    records = [d for name, d in bag.contents.metadata if name == 'parameters']
    grids = [(int(d['_time_ns']), d['grid_points']) for d in records]
    # at start, at the change (the running model's grid), at the swap (the new one)
    assert grids == [(0, '20'), (10_000_000, '20'), (round(took_over_at * 1e9), '60')]
    result = replay_node.resimulate(bag)
    assert not result.problems, result.report()
    assert result.parameter_changes == 2 and result.commands == 2
    assert result.outputs > 3 * 700
    assert result.largest == 0.0, result.report()
