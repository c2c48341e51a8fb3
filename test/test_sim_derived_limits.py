"""max_velocity and max_torque of 0 are derived from the scene: no allowed step faults."""
import math

from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.sim import settings as sim_settings
from flexbeam_sim.sim.engine import CommandRefused
from flexbeam_sim.sim.engine import Engine
from flexbeam_sim.sim.engine import Limits
from flexbeam_sim.sim.engine import SAFE_FRACTION
from flexbeam_sim.sim.settings import derived_max_velocity
import pytest

DERIVED = Limits(max_velocity=0.0, max_torque=0.0)    # the node's defaults


def engine(scene='scenes/thesis.yaml', limits=DERIVED):
    return Engine(Plant(load_scene(scene), 20, 1e-3), limits)


def refusal(e, kind, value) -> str:
    before = (e.plant.state.theta, e.plant.hub_rate, e.drive.mode, e.drive.rate,
              e.drive.torque, e.accepted)
    with pytest.raises(CommandRefused) as err:
        e.command(kind, value)
    assert (e.plant.state.theta, e.plant.hub_rate, e.drive.mode, e.drive.rate,
            e.drive.torque, e.accepted) == before
    return str(err.value)


def peak_tip(e, seconds) -> float:
    """Step `seconds`; the largest tip deflection over the beam length (None on a fault)."""
    peak = 0.0
    for _ in range(int(round(seconds / e.plant.time_step))):
        if not e.step():
            return None
        peak = max(peak, abs(e.plant.tip_deflection))
    return peak / e.plant.beam.length


def test_the_thesis_scene_derives_its_limits():
    e = engine()
    first = e.physics.critical_rate
    assert first == pytest.approx(7.58, abs=0.05)      # the thesis beam, in rad/s
    assert e.limits.max_velocity == pytest.approx(SAFE_FRACTION * first)
    assert e.limits.max_torque == pytest.approx(SAFE_FRACTION * e.physics.step_torque)
    assert e.limits.max_torque == pytest.approx(0.8 * 0.0236, rel=0.01)
    text = e.derived.describe()
    assert 'first natural frequency 7.58 rad/s' in text
    assert 'without centrifugal stiffening the linear model diverges' in text
    assert 'validity limit' in text and 'may jump the rate by at most' in text
    # the accuracy target judges the scene up to the same derived rate
    assert derived_max_velocity(load_scene('scenes/thesis.yaml')) == e.limits.max_velocity


def test_with_stiffening_the_bound_is_the_first_frequency_at_rest():
    e = engine('scenes/fast_spin.yaml')
    assert e.physics.critical_rate == math.inf
    assert e.limits.max_velocity == pytest.approx(e.physics.first_frequency)
    assert 'centrifugal stiffening keeps the model bounded' in e.derived.describe()


def test_a_command_just_above_a_derived_limit_is_refused_with_the_reason():
    e = engine()
    limit = e.limits.max_velocity
    text = refusal(e, 'velocity', 1.01 * limit)
    assert 'first natural frequency 7.58 rad/s' in text
    assert 'without centrifugal stiffening the linear model diverges' in text
    assert 'at or above the first natural frequency' in refusal(e, 'velocity', 8.0)
    jump = e.derived.rate_jump
    assert 'impulse would bend the tip' in refusal(e, 'velocity', 1.01 * jump)
    text = refusal(e, 'torque', 1.01 * e.limits.max_torque)
    assert 'validity limit of the linear model' in text
    e.command('velocity', 0.99 * jump)                  # below both: accepted


def test_an_explicit_limit_overrides_the_derived_one():
    e = engine(limits=Limits(max_velocity=10.0, max_torque=10.0))
    e.command('velocity', 8.0)
    e.command('torque', 5.0)
    e = engine(limits=Limits(max_velocity=10.0, max_torque=0.0))
    assert e.limits.max_velocity == 10.0
    assert 'validity' in refusal(e, 'torque', 1.0)


@pytest.mark.parametrize('scene', ['scenes/thesis.yaml', 'scenes/payload.yaml'])
def test_no_allowed_step_from_rest_faults_the_model(scene):
    # one step: a second jump while the beam rings can add to the swing (docs/robustness.md)
    e = engine(scene)
    jump = 0.999 * e.derived.rate_jump
    e.command('velocity', jump)
    assert peak_tip(e, 5.0) is not None, e.fault
    for sign in (1.0, -1.0):
        e = engine(scene)
        e.command('torque', sign * 0.999 * e.limits.max_torque)
        # as long as the test beside the bound (test_sim_hostile_commands) holds it
        assert peak_tip(e, 1.5) is not None, e.fault


def test_a_trajectory_above_the_derived_rate_names_the_reason():
    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectory
    from trajectory_msgs.msg import JointTrajectoryPoint
    msg = JointTrajectory(joint_names=['hub'])
    for t, p, v in ((0, 0.0, 0.0), (5, 17.5, 7.0), (10, 35.0, 0.0)):
        msg.points.append(JointTrajectoryPoint(positions=[p], velocities=[v],
                                               time_from_start=Duration(sec=t)))
    text = refusal(engine(), 'trajectory', msg)
    assert 'max_velocity' in text and 'first natural frequency 7.58 rad/s' in text


def test_the_node_settings_default_to_derived():
    from flexbeam_sim.nodes.sim_node import PARAMETERS
    assert PARAMETERS['max_velocity'][0] == 0.0 and PARAMETERS['max_torque'][0] == 0.0
    assert sim_settings.limits({'max_velocity': 0.0, 'max_torque': 0.0}) == DERIVED


def _number(pattern, text) -> float:
    import re
    found = re.search(pattern, text)
    assert found, (pattern, text)
    return float(found.group(1))


@pytest.mark.parametrize('scene', ['scenes/thesis.yaml', 'scenes/payload.yaml',
                                   'scenes/fast_spin.yaml'])
def test_the_logged_limits_are_accepted_as_written(scene):
    # issue 28 item 10: "max_torque 0.01892" copied from the log was refused
    e = engine(scene)
    text = e.derived.describe()
    torque = _number(r'max_torque ([0-9.e+-]+) N m', text)
    velocity = _number(r'max_velocity ([0-9.e+-]+) rad/s', text)
    jump = _number(r'jump the rate by at most ([0-9.e+-]+) rad/s', text)
    assert torque <= e.limits.max_torque and velocity <= e.limits.max_velocity
    assert jump <= e.derived.rate_jump
    for sign in (1.0, -1.0):
        e.command('torque', sign * torque)
    e.command('velocity', jump)                          # from rest: the largest jump
    e = engine(scene)
    e.plant.state = e.plant.model.resumed_state(0.0, (velocity - 0.5 * jump)
                                                * e.plant.beam.time_scale, 0.0)
    e.command('velocity', velocity)
    # and the limit a refusal names is accepted too
    e = engine(scene)
    named = _number(r'exceeds max_torque ([0-9.e+-]+) N m', refusal(e, 'torque', 1.0))
    e.command('torque', named)
    named = _number(r'more than ([0-9.e+-]+) rad/s', refusal(e, 'velocity', 0.99 * velocity))
    e.command('velocity', named)


def test_a_shown_limit_is_never_above_the_limit_and_one_last_digit_below_at_most():
    from flexbeam_sim.sim.shown import shown_limit
    import numpy as np
    rng = np.random.default_rng(3)
    for value in np.concatenate([10.0 ** rng.uniform(-8, 5, 2000), [0.4574, 1000.0, 1e4]]):
        for digits in (3, 4, 6):
            shown = float(shown_limit(float(value), digits))
            assert shown <= value
            assert value - shown <= 10.0 ** (math.floor(math.log10(value)) - digits + 1) * 1.0001
