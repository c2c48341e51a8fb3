"""The maneuver planner against the exact modal solution (no ROS)."""
import math

from flexbeam_sim.model import methods
from flexbeam_sim.model.maneuvers import VelocitySteps
from flexbeam_sim.model.modal import cancelling_final_time
from flexbeam_sim.model.modal import ModalBeam
from flexbeam_sim.model.modal import pulse_residual_amplitude
from flexbeam_sim.model.params import load_beam
from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.paths import default_beam_file
from flexbeam_sim.planning import planner
from flexbeam_sim.planning.planner import PlanError
from flexbeam_sim.planning.planner import PlanningModel
import numpy as np
import pytest

BEAM = load_beam(default_beam_file())
EXACT = PlanningModel(BEAM)
GRID = PlanningModel(BEAM, grid_points=20, method='fd-staggered', time_step=1e-3)
ANGLE = math.pi / 2


def missed(model, mode, angle=ANGLE, k=6):
    """
    Plan a pulse through the same angle that misses the cancelling te by a quarter period.

    (Half a period, the worst case, bends the thesis's beam beyond 10 % of L.)
    """
    te = planner.cancelling_pulse_time(model, angle, mode, k)
    kappa = planner.frequency_at_spin(model, mode, angle / te * BEAM.time_scale) / BEAM.time_scale
    return planner.pulse_for_time(model, angle, te + 0.5 * math.pi / kappa)


def test_thesis_case_final_time():
    plan = planner.plan_maneuver(EXACT, ANGLE, mode=1, k=6)
    assert plan.final_time / BEAM.time_scale == pytest.approx(33456.3, abs=0.05)
    assert plan.final_time == pytest.approx(4.98, abs=0.005)
    assert plan.rate == pytest.approx(ANGLE / plan.final_time, rel=1e-15)
    # the general root finder agrees with the closed form of thesis eq. 4.15
    w1 = ModalBeam.build(BEAM.nondimensional(), 1).frequency[0]
    closed_form = cancelling_final_time(w1, ANGLE, 6)
    assert plan.final_time / BEAM.time_scale == pytest.approx(closed_form, rel=1e-12)
    assert plan.profile == VelocitySteps((0.0, plan.final_time), (plan.rate, 0.0))
    assert plan.residual[0] < 1e-12
    assert plan.residual[0] < 1e-9 * missed(EXACT, 1).residual[0]
    assert plan.residual[1] > 1e-4     # the other modes do ring
    assert 0.0 < plan.peak_tip_deflection < 0.1 * BEAM.length


def test_residuals_match_the_closed_form():
    plan = planner.pulse_for_time(EXACT, ANGLE, 5.0)
    nd = BEAM.nondimensional()
    closed = pulse_residual_amplitude(ModalBeam.build(nd, 4), plan.rate * BEAM.time_scale,
                                      5.0 / BEAM.time_scale)
    assert np.array(plan.residual) == pytest.approx(2 * BEAM.length * closed, rel=1e-9)


def test_pulse_for_rate_is_pulse_for_time():
    by_rate = planner.pulse_for_rate(EXACT, ANGLE, 0.3)
    assert by_rate.final_time == pytest.approx(ANGLE / 0.3, rel=1e-15)
    assert by_rate.residual == planner.pulse_for_time(EXACT, ANGLE, ANGLE / 0.3).residual


def test_mode_two_cancelled():
    plan = planner.cancelling_pulse(EXACT, ANGLE, mode=2, k=50)
    modes = ModalBeam.build(BEAM.nondimensional(), 2)
    kappa2 = math.sqrt(modes.frequency[1] ** 2 - (plan.rate * BEAM.time_scale) ** 2)
    assert kappa2 * plan.final_time / BEAM.time_scale == pytest.approx(100 * math.pi, rel=1e-12)
    assert plan.residual[1] < 1e-9 * missed(EXACT, 2, k=50).residual[1]
    assert plan.residual[0] > 1e-4


def test_grid_plan_uses_the_grid_frequency():
    exact, grid = (planner.cancelling_pulse(m, ANGLE) for m in (EXACT, GRID))
    nd = BEAM.nondimensional()
    model = methods.compile_model(nd, 20, 1e-3 / BEAM.time_scale, 'fd-staggered')
    w_grid = methods.fd_modes(model, 1)[0][0]
    # without the time scheme's shift it is the core's fd_cancelling_final_time
    untimed = planner.cancelling_pulse_time(PlanningModel(BEAM, 20, 'fd-staggered'), ANGLE, 1, 6)
    grid_final_time = cancelling_final_time(w_grid, ANGLE, 6)
    assert untimed / BEAM.time_scale == pytest.approx(grid_final_time, rel=1e-10)
    assert grid.final_time < exact.final_time      # the grid is 0.13 % stiffer
    assert grid.final_time == pytest.approx(untimed, rel=1e-4)
    # in the simulator's own scheme the grid plan cancels far better than the exact one
    worst = missed(GRID, 1)
    assert grid.grid_residual[0] < 1e-4 * worst.grid_residual[0]
    exact_in_sim = planner.pulse_for_time(GRID, ANGLE, exact.final_time)
    assert 0.01 < exact_in_sim.grid_residual[0] / worst.grid_residual[0] < 0.06


@pytest.mark.parametrize('shaper', ['zv', 'zvd'])
def test_input_shapers_cancel_their_mode(shaper):
    plan = planner.plan_maneuver(EXACT, ANGLE, final_time=5.0, mode=1, shape=shaper)
    plain = planner.pulse_for_time(EXACT, ANGLE, 5.0)
    assert plan.profile.angle(plan.duration) == pytest.approx(ANGLE, rel=1e-13)
    assert plan.residual[0] < 1e-10 * plain.residual[0]
    impulses = [j for _, j in plan.edge_impulses]
    assert len(impulses) == 2 * len(planner.SHAPERS[shaper])
    assert sum(impulses) == pytest.approx(0.0, abs=1e-15)
    # the shaper lengthens the maneuver by one (ZV) or two (ZVD) half periods per edge
    half = 0.5 / plan.mode_frequencies[0]
    added_half_periods = len(planner.SHAPERS[shaper]) - 1
    assert plan.duration - 5.0 == pytest.approx(half * added_half_periods, rel=2e-3)
    shaped_mode2 = planner.plan_maneuver(EXACT, ANGLE, final_time=5.0, mode=2, shape=shaper)
    assert shaped_mode2.residual[1] < 1e-10 * plain.residual[1]


def test_smoothed_pulse():
    plan = planner.plan_maneuver(EXACT, ANGLE, final_time=5.0, shape='smoothed')
    plain = planner.pulse_for_time(EXACT, ANGLE, 5.0)
    assert plan.profile.angle(plan.duration) == pytest.approx(ANGLE, rel=1e-12)
    assert plan.peak_tip_deflection < 0.5 * plain.peak_tip_deflection
    # edges of 1.5 first-mode periods leave mode 1 nearly at rest, whatever te
    assert plan.residual[0] < 0.01 * plain.residual[0]
    plain_impulse = max(abs(j) for _, j in plain.edge_impulses)
    assert max(abs(j) for _, j in plan.edge_impulses) < 0.01 * plain_impulse
    with pytest.raises(PlanError, match='longer than half'):
        planner.plan_maneuver(EXACT, ANGLE, final_time=1.0, shape='smoothed', ramp=0.6)


def test_sequences():
    one = planner.cancelling_pulse(EXACT, ANGLE)
    back = planner.sequence(one, repeat=2, back_and_forth=True)
    assert back.angle == pytest.approx(0.0, abs=1e-15)
    assert back.profile.rates == (one.rate, -one.rate, 0.0)       # no rest between
    assert back.residual[0] < 1e-12
    again = planner.sequence(one, repeat=3, dwell=0.5)
    assert again.angle == pytest.approx(3 * ANGLE)
    assert again.profile.angle(again.duration) == pytest.approx(3 * ANGLE)
    assert again.duration == pytest.approx(3 * one.duration + 1.0)
    assert again.residual[0] < 1e-12
    joined = planner.sequence(one, repeat=2)        # back to back: one long pulse
    assert joined.profile.rates == (one.rate, 0.0)
    with pytest.raises(PlanError, match='repeat'):
        planner.sequence(one, repeat=0)


def test_torque_expectation():
    plan = planner.cancelling_pulse(EXACT, ANGLE)
    (t0, start), (t1, stop) = plan.edge_impulses
    assert (t0, t1) == (0.0, plan.final_time)
    assert start == pytest.approx(BEAM.hub_inertia * plan.rate) and stop == pytest.approx(-start)
    assert 0.0 < plan.peak_torque < 1.0
    text = plan.describe()
    for expected in ('te = 4.98', 'rate = 0.3153', 'N m s', 'peak hub torque',
                     'mode 1 (1.2057 Hz)', 'mode 4'):
        assert expected in text


@pytest.mark.parametrize('call, reason', [
    (lambda: planner.pulse_for_time(EXACT, 0.0, 5.0), 'angle must be a positive'),
    (lambda: planner.pulse_for_time(EXACT, -1.0, 5.0), 'angle must be a positive'),
    (lambda: planner.pulse_for_time(EXACT, math.nan, 5.0), 'angle must be a positive'),
    (lambda: planner.pulse_for_time(EXACT, ANGLE, 0.0), 'final time must be a positive'),
    (lambda: planner.pulse_for_time(EXACT, ANGLE, -2.0), 'final time must be a positive'),
    (lambda: planner.pulse_for_time(EXACT, ANGLE, math.inf), 'final time must be a positive'),
    (lambda: planner.pulse_for_rate(EXACT, ANGLE, 7.6), 'at or above the first natural frequency'),
    (lambda: planner.pulse_for_rate(EXACT, 100.0, 7.5757),
     'at or above the first natural frequency'),
    (lambda: planner.pulse_for_time(EXACT, ANGLE, 0.5), 'beyond the 10 %'.replace(' %', '%')),
    (lambda: planner.cancelling_pulse(EXACT, ANGLE, mode=2, k=1), 'choose a larger k'),
    (lambda: planner.cancelling_pulse(EXACT, ANGLE, mode=2, k=5), 'beyond the 10%'),
    (lambda: planner.cancelling_pulse(EXACT, ANGLE, mode=1, k=0), 'positive integer'),
    (lambda: planner.cancelling_pulse(EXACT, ANGLE, mode=0, k=6), 'mode must be 1 or more'),
    (lambda: planner.plan_maneuver(EXACT, ANGLE, shape='triangle'), 'unknown shape'),
    (lambda: planner.plan_maneuver(EXACT, ANGLE, final_time=-1.0), 'final_time must be 0'),
    (lambda: PlanningModel(BEAM, grid_points=3), 'grid_points'),
])
def test_refusals_give_the_reason(call, reason):
    with pytest.raises(PlanError, match=reason):
        call()
    assert issubclass(PlanError, ValueError)


def test_stiffened_scene_torque_is_what_the_simulator_measures_and_says_where_from():
    # fast_spin has no closed form: the plan's torque comes from a reference grid,
    # whose steps at the rate jumps hold the jumps' impulses; between the jumps it
    # must be what the simulator measures there (an independent run of the plant).
    scene = load_scene('scenes/fast_spin.yaml')
    effects = scene.undamped().compiled_effects()
    plan = planner.plan_maneuver(PlanningModel(scene.beam, effects=effects), ANGLE)
    # the peak right after a jump holds the ringing of every mode a grid resolves, so it is
    # compared on the reference's own scheme (the finite differences)
    plant = Plant(scene, 20, 1e-3, 'fd-staggered')
    steps, torques = plan.profile, []
    rate_before = 0.0
    for i in range(int(round((steps.times[-1] + 1.0) / 1e-3))):
        t = (i + 0.5) * 1e-3
        rate = float((steps.angle(t + 0.5e-3) - steps.angle(t - 0.5e-3)) / 1e-3)
        plant.step_velocity(rate)
        if abs(rate - rate_before) < 1e-9:        # not a step that takes a jump
            torques.append(abs(plant.hub_torque))
        rate_before = rate
    measured = max(torques)
    assert plan.peak_torque == pytest.approx(measured, rel=0.05)
    text = plan.describe()
    assert 'between the jumps' in text and 'finite differences' in text
    assert 'mode series' not in text


def test_the_printout_says_the_linear_models_own_error_and_when_a_target_cannot_be_met():
    from flexbeam_sim.planning import model_form
    plan = planner.cancelling_pulse(EXACT, ANGLE)
    amplitude = plan.peak_tip_deflection / BEAM.length
    gap = model_form.linear_model_error(amplitude)
    assert 0.0 < gap
    said = plan.describe()
    assert f"the linear beam's own error at this deflection: about {gap:.3%}" in said
    assert 'large_deflection' in said
    loose = plan.describe(accuracy_target=2 * gap)
    assert f'within the accuracy target {2 * gap:.3g}' in loose and 'large_deflection' not in loose
    tight = plan.describe(accuracy_target=0.5 * gap)
    assert f'the accuracy target {0.5 * gap:.3g} cannot be met by the linear model' in tight
    assert 'scene switch large_deflection' in tight
    # a tenth of the turn bends the beam a tenth as much: less of the linear model's own error
    small = planner.cancelling_pulse(EXACT, 0.1 * ANGLE)
    assert model_form.linear_model_error(small.peak_tip_deflection / BEAM.length) < gap
