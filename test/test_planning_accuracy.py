"""The accuracy target: the pick is the cheapest measured one, and it keeps its promise."""
import math
import os

from flexbeam_sim.model import methods
from flexbeam_sim.model.maneuvers import rectangular_pulse
from flexbeam_sim.model.modal import cancelling_final_time
from flexbeam_sim.model.modal import ModalBeam
from flexbeam_sim.model.params import load_beam
from flexbeam_sim.nodes.sim_node import SimNode
from flexbeam_sim.planning import accuracy
from flexbeam_sim.tools.thesis import default_beam_file
import pytest
import rclpy
from ros_domains import take_domain


def test_the_pick_is_the_cheapest_measured_configuration_meeting_the_target():
    rows = accuracy.load_cost_model()
    choice = accuracy.choose(0.01, 'fd', rows)
    assert choice.expected_error <= 0.01
    for other in (accuracy.choose(t, 'fd', rows) for t in (0.02, 0.05)):
        assert other.wall_per_simulated_second <= choice.wall_per_simulated_second
    tighter = accuracy.choose(0.005, 'fd', rows)
    assert tighter.wall_per_simulated_second >= choice.wall_per_simulated_second


def test_the_pick_meets_the_target_when_run():
    choice = accuracy.choose(0.01, 'fd')
    beam = load_beam(default_beam_file())
    nd = beam.nondimensional()
    te = cancelling_final_time(ModalBeam.build(nd, 1).frequency[0], math.pi / 2, 6)
    profile = rectangular_pulse(math.pi / 2 / te, te)
    dt = choice.time_step / beam.time_scale
    end = 1.2 * te
    fd = methods.simulate(nd, profile, end, 'fd', grid_points=choice.grid_points, time_step=dt)
    exact = methods.exact_solution(nd, profile, end, time_step=dt, n_modes=60)
    assert methods.relative_error(fd.tip_deflection, exact.tip_deflection)[1] <= 0.01


@pytest.mark.parametrize('target,says', [(0.0001, 'most accurate measured'), (1.5, 'fraction')])
def test_an_unreachable_or_invalid_target_is_refused_with_what_can_be_had(target, says):
    with pytest.raises(accuracy.AccuracyError, match=says):
        accuracy.choose(target)


def test_the_simulator_takes_an_accuracy_target_instead_of_a_grid():
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=take_domain())
    try:
        node = SimNode(context=context, namespace=f'/t{os.getpid()}_acc',
                       parameter_overrides=[rclpy.parameter.Parameter('accuracy_target', value=0.01),
                                            rclpy.parameter.Parameter('real_time_factor', value=0.0),
                                            rclpy.parameter.Parameter('stop_time', value=0.01)])
        choice = accuracy.choose(0.01, 'fd')
        plant = node.engine.plant
        assert (plant.grid_points, plant.time_step) == (choice.grid_points, choice.time_step)
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)
