"""
A hub sliding to rest under a torque between Coulomb and breakaway sticks (issue 30).

Whatever the phase of the rate's zero crossing inside the step: the rate's
arrival is swept over many phases of a step, for every method, on the
rigid arm and on a flexible one, against the event-driven stick-slip
integration of test/oracles.py (the hub and the beam's modes).
"""
from dataclasses import replace
import math

from flexbeam_sim.model.hub import HubFriction
from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.scene import load_scene
import numpy as np
from oracles import cantilever_modes
from oracles import rigid_inertia
from oracles import stick_slip_hub
import pytest

METHODS = ['fd-staggered', 'fd-ghost', 'thesis', 'hermite']
COULOMB, BREAKAWAY = 0.006, 0.009          # N m
PHASES = 40                                # arrivals per step, evenly spread
RIGID = load_scene('scenes/rigid.yaml')
# a heavy hub, so that the beam's ringing after the stop stays well inside the
# margin between the applied torque and the breakaway torque (the oracle checks it)
HEAVY = replace(load_scene('scenes/thesis.yaml'),
                beam=replace(load_scene('scenes/thesis.yaml').beam, hub_inertia=0.5))


def _nondimensional(scene):
    """Scales and the oracle's hub inertia and modes, from the scene's SI parameters."""
    b = scene.beam
    time_scale = b.length * math.sqrt(b.density / b.youngs_modulus)
    torque_scale = b.area * b.youngs_modulus * b.length
    mass_scale = b.density * b.area * b.length ** 3
    hub_radius = b.hub_radius / b.length
    inertia = rigid_inertia(b.hub_inertia / mass_scale, hub_radius)
    modes = cantilever_modes(hub_radius, b.second_moment / (b.area * b.length ** 2), 6) \
        if scene.effects.flexure else ((), ())
    return time_scale, torque_scale, inertia, modes


def _sweep(scene, torque, dt, steps_sliding=30):
    """Arrival rates (rad/s, against the torque) that put the stop at PHASES phases of a step."""
    time_scale, torque_scale, inertia, _ = _nondimensional(scene)
    decel = (abs(torque) + COULOMB) / torque_scale / inertia / time_scale ** 2   # rad/s^2
    phases = (np.arange(PHASES) + 0.5) / PHASES
    return -math.copysign(1.0, torque) * (steps_sliding + phases) * decel * dt


def _oracle(scene, rate0, torque, t_end, viscous=0.0):
    time_scale, torque_scale, inertia, (w, b) = _nondimensional(scene)
    theta, rate, events = stick_slip_hub(t_end / time_scale, rate0 * time_scale,
                                         torque / torque_scale, COULOMB / torque_scale,
                                         BREAKAWAY / torque_scale, inertia,
                                         viscous / (torque_scale * time_scale),
                                         frequencies=w, couplings=b)
    return theta, rate / time_scale, [(t * time_scale, kind) for t, kind in events]


def _run(scene, method, rate0, torque, dt, steps, viscous=0.0):
    s = replace(scene, drive='torque',
                hub_friction=HubFriction(viscous=viscous, coulomb=COULOMB, breakaway=BREAKAWAY))
    plant = Plant(s, 20, dt, method)
    plant.state = plant.model.resumed_state(0.0, rate0 * plant.beam.time_scale, 0.0)
    rates = np.empty(steps)
    for k in range(steps):
        plant.step_torque(torque)
        rates[k] = plant.hub_rate
    return plant.hub_angle, rates


def _angle_tolerance(rate0, rates, dt):
    """
    How far the rest angle may be from the oracle's: the stop falls somewhere in its step.

    A step's travel at the deceleration, twice; and half a step at the start
    rate, because the FD and rigid models' rate is the step behind's (the
    resumed rate holds half a step before the start).
    """
    decel = abs(rates[1] - rates[0]) / dt
    return 0.5 * abs(rate0) * dt + 2.0 * decel * dt ** 2


@pytest.mark.parametrize('dt', [1e-3, 1e-4])
@pytest.mark.parametrize('torque, viscous', [(0.0081, 0.0), (-0.0081, 0.0), (0.0089, 0.0),
                                             (0.0081, 0.004)])     # lab_motor's viscous part
def test_a_rigid_hub_sticks_at_every_arrival_phase_below_breakaway(torque, viscous, dt):
    # a rigid scene is the rigid arm whatever the method
    steps = 50
    for rate0 in _sweep(RIGID, torque, dt):
        theta, rate, events = _oracle(RIGID, rate0, torque, steps * dt, viscous)
        assert rate == 0.0 and [e for _, e in events] == ['stick']
        angle, rates = _run(RIGID, 'hermite', rate0, torque, dt, steps, viscous)
        stop = int(events[0][0] / dt)
        assert np.all(rates[stop + 1:] == 0.0), (rate0, rates)
        assert angle == pytest.approx(theta, abs=_angle_tolerance(rate0, rates, dt))


@pytest.mark.parametrize('method', METHODS)
def test_a_flexible_arm_sticks_at_every_arrival_phase_below_breakaway(method):
    dt, torque, steps = 1e-3, 0.0081, 70
    for rate0 in _sweep(HEAVY, torque, dt):
        theta, rate, events = _oracle(HEAVY, rate0, torque, steps * dt)
        assert rate == 0.0 and [e for _, e in events] == ['stick']
        angle, rates = _run(HEAVY, method, rate0, torque, dt, steps)
        stop = int(events[0][0] / dt)
        assert np.all(rates[stop + 1:] == 0.0), (method, rate0, rates)
        assert angle == pytest.approx(theta, abs=_angle_tolerance(rate0, rates, dt))


@pytest.mark.parametrize('method', METHODS)
@pytest.mark.parametrize('scene', [RIGID, HEAVY], ids=['rigid', 'flexible'])
def test_above_breakaway_the_hub_stops_and_turns_back(scene, method):
    # the stick must not hold a hub the applied torque breaks away at once
    dt, torque, steps = 1e-3, 0.0105, 70
    for rate0 in _sweep(scene, torque, dt)[::8]:
        theta, rate, events = _oracle(scene, rate0, torque, steps * dt)
        assert [e for _, e in events] == ['stick', 'slip'] and rate > 0.0
        angle, rates = _run(scene, method, rate0, torque, dt, steps)
        accel = (torque - COULOMB) / (torque + COULOMB) * abs(rates[1] - rates[0]) / dt
        # the turn back falls within a step of the oracle's
        assert rates[-1] == pytest.approx(rate, abs=1.5 * accel * dt)
