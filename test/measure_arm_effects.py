"""
Print how far the arm effects are from their oracles (the figures in docs/arm_effects.md).

    python test/measure_arm_effects.py

The set-ups of test_model_arm_effects.py, printed rather than asserted.
"""
from dataclasses import replace
from pathlib import Path
import sys

sys.path.insert(0, str(Path(__file__).resolve().parent))

from flexbeam_sim.model.actuator import Actuator  # noqa: E402
from flexbeam_sim.model.actuator import VelocityLoop  # noqa: E402
from flexbeam_sim.model.hub import HubFriction  # noqa: E402
from flexbeam_sim.model.plant import Plant  # noqa: E402
from flexbeam_sim.model.scene import load_scene  # noqa: E402
import numpy as np  # noqa: E402
from oracles import breakaway_rate  # noqa: E402
from oracles import coulomb_spin_down  # noqa: E402
from oracles import first_order_lag_delay  # noqa: E402
from oracles import pi_velocity_step  # noqa: E402
from oracles import viscous_spin_down  # noqa: E402

RIGID, DT = load_scene('scenes/rigid.yaml'), 1e-3
J = RIGID.rigid_inertia


def _series(plant, command, steps, what='hub_rate'):
    out = np.empty(steps)
    for k in range(steps):
        command(plant, k)
        out[k] = getattr(plant, what)
    return out


def _spinning(**parts):
    plant = Plant(replace(RIGID, drive='torque', **parts), 20, DT)
    plant.state.theta = DT          # turning at 1 rad/s
    return plant


def main():
    free = lambda p, k: p.step_torque(0.0)  # noqa: E731
    rate = _series(_spinning(hub_friction=HubFriction(viscous=0.004)), free, 3000)
    t = np.arange(1, 3001) * DT
    print('viscous spin-down: largest relative error vs exp',
          f'{np.max(np.abs(rate / viscous_spin_down(1.0, 0.004, J, t) - 1)):.2g}')
    rate = _series(_spinning(hub_friction=HubFriction(coulomb=0.005)), free, 4000)
    t = np.arange(1, 4001) * DT
    stop = J / 0.005
    print('Coulomb spin-down: largest error',
          f'{np.max(np.abs(rate - coulomb_spin_down(1.0, 0.005, J, t))):.2g} rad/s;',
          f'at rest from {t[np.argmax(rate == 0)]:.4g} s (oracle {stop:.5g} s);',
          f'{np.count_nonzero(rate[t > stop + DT])} non-zero rates after')
    plant = Plant(replace(RIGID, drive='torque',
                          hub_friction=HubFriction(coulomb=0.01, breakaway=0.025)), 20, DT)
    rate = _series(plant, lambda p, k: p.step_torque(0.05 * k * DT), 1000)
    expected = breakaway_rate((np.arange(1000) + 0.5) * DT, 0.05, 0.01, 0.025, J)
    print(f'breakaway 0.025 N m: first moving step at {0.05 * np.argmax(rate != 0) * DT:.5g} N m;',
          f'largest rate error after it {np.max(np.abs(rate - expected)):.2g} rad/s')
    plant = Plant(replace(RIGID, drive='torque', actuator=Actuator(torque_limit=0.02)), 20, DT)
    plant.step_torque(0.3)
    print(f'torque limit 0.02 N m, command 0.3 N m: hub torque {plant.hub_torque:.6g} N m')
    thesis = load_scene('scenes/thesis.yaml')
    plant = Plant(replace(thesis, drive='torque', actuator=Actuator(bandwidth=20.0)), 20, DT)
    torque = _series(plant, lambda p, k: p.step_torque(0.01), 200, 'hub_torque')
    lag = 0.01 * (1.0 - np.diff(first_order_lag_delay(np.arange(0, 201) * DT, 20.0)) / DT)
    print('torque bandwidth 20 Hz: largest relative error of the step means',
          f'{np.max(np.abs(torque / lag - 1)):.2g}')
    bandwidth = load_scene('scenes/lab_motor.yaml').actuator.bandwidth
    for h in (1e-4, 5e-4, 1e-3, 2e-3):
        plants = [Plant(replace(RIGID, drive='torque', actuator=actuator), 20, h)
                  for actuator in (Actuator(bandwidth=bandwidth), None)]
        for _ in range(int(0.02 / h)):
            for plant in plants:
                plant.step_torque(0.01)
        delay = (plants[1].hub_rate - plants[0].hub_rate) * J / 0.01
        oracle = first_order_lag_delay(0.02, bandwidth)
        print(f'lab_motor torque lag {bandwidth:g} Hz, dt {h:g} s: the rate trails by',
              f'{delay * 1e3:.4g} ms (oracle {oracle * 1e3:.4g} ms)')
    _arrivals()
    for h in (1e-3, 1e-4):
        scene = replace(RIGID, actuator=Actuator(velocity_loop=VelocityLoop(2.0, 0.7)))
        n = int(1.5 / h)
        rate = _series(Plant(scene, 20, h), lambda p, k: p.step_velocity(0.2), n)
        t = np.arange(1, n + 1) * h
        every = max(1, n // 150)
        error = np.max(np.abs(rate[::every] - 0.2 * pi_velocity_step(t[::every], 2.0, 0.7)))
        print(f'PI loop 2 Hz, damping 0.7, dt {h:g} s: largest error / step {error / 0.2:.2g}')


def _arrivals(phases=40):
    """Arrivals at rest under a torque between Coulomb and breakaway that never stick."""
    thesis = load_scene('scenes/thesis.yaml')
    heavy = replace(thesis, beam=replace(thesis.beam, hub_inertia=0.5))
    friction = HubFriction(coulomb=0.006, breakaway=0.009)
    for name, scene in (('rigid', RIGID), ('flexible, hub 0.5 kg m^2', heavy)):
        for method in ('fd-staggered', 'fd-ghost', 'thesis', 'hermite'):
            counts = []
            for u in (0.0081, 0.0089):
                decel = (u + 0.006) / scene.rigid_inertia
                missed = 0
                for phase in (np.arange(phases) + 0.5) / phases:
                    plant = Plant(replace(scene, drive='torque', hub_friction=friction), 20, DT,
                                  method)
                    rate0 = -(30 + phase) * decel * DT
                    plant.state = plant.model.resumed_state(0.0, rate0 * plant.beam.time_scale,
                                                            0.0)
                    for _ in range(80):
                        plant.step_torque(u)
                    missed += plant.hub_rate != 0.0
                counts.append(f'{missed}/{phases} at {u:g} N m')
            print(f'arrivals never stuck (coulomb 0.006, breakaway 0.009 N m), {name},',
                  f"{method}: {', '.join(counts)}")


if __name__ == '__main__':
    main()
