"""
Print the figures of docs/numerics.md, "Large deflections".

    python test/measure_large_deflection.py


The same four checks test_model_large_deflection.py asserts, with their numbers.
"""
import math
from pathlib import Path
import sys

sys.path.insert(0, str(Path(__file__).resolve().parent))

from flexbeam_sim.model.large_deflection import LargeDeflectionModel  # noqa: E402
from flexbeam_sim.model.maneuvers import SmoothedPulse  # noqa: E402
from flexbeam_sim.model.methods import simulate  # noqa: E402
from large_deflection_cases import BEAM, bent, LINEAR, ON, T  # noqa: E402
import numpy as np  # noqa: E402
import oracles  # noqa: E402


def main():
    h = 2e-3 / T
    print('linear limit: largest tip / torque gap to the linear model, over its peak')
    for angle in (0.5, 0.05, 0.005, 0.0005, 5e-8):
        profile = SmoothedPulse(angle, 0.3 / T, 0.05 / T)
        runs = [simulate(BEAM, profile, 0.4 / T, grid_points=6, time_step=h, effects=e)
                for e in (ON, LINEAR)]
        tips = [r.tip_deflection for r in runs]
        torques = [r.hub_torque for r in runs]
        torque_gap = np.nanmax(np.abs(torques[0] - torques[1])) / np.nanmax(np.abs(torques[1]))
        print(f'  angle {angle:g} rad: peak tip {np.max(np.abs(tips[1])):.3e} L, '
              f'tip gap {np.max(np.abs(tips[0] - tips[1])) / np.max(np.abs(tips[1])):.3e}, '
              f'torque gap {torque_gap:.3e}')
    print('free beam from a 10 % tip deflection, 8 elements: largest energy change / energy')
    for k in (1, 2, 4):
        model = LargeDeflectionModel.build(BEAM, 8, 2.0 / k, effects=ON)
        state = bent(model, 0.1)
        e0 = model.energy(state)
        drift = 0.0
        for _ in range(200 * k):
            model.step_angle(state, 0.0)
            drift = max(drift, abs(model.energy(state) - e0) / e0)
        print(f'  step {2.0 / k:g} (L/c): {drift:.3e}')
    print('spinning at 2 rad/s from 10 %, 6 elements: tip error at t = 40 against 1/640')
    rate, end = 2.0 * T, 40.0

    def tip_at_end(h):
        model = LargeDeflectionModel.build(BEAM, 6, h, effects=ON)
        state = bent(model, 0.1, rate)
        for _ in range(int(round(end / h))):
            model.step_angle(state, state.theta + rate * h)
        return model.tip_deflection(state)
    reference = tip_at_end(end / 640)
    errors = [abs(tip_at_end(end / m) - reference) for m in (10, 20, 40, 80)]
    print('  ' + ', '.join(f'{e:.3e}' for e in errors),
          ' orders', ', '.join(f'{math.log2(a / b):.2f}' for a, b in zip(errors, errors[1:])))
    print('static tip under a dead tip load P L^2/EI = 1 against the elastica')
    x, y, alpha = oracles.elastica_tip(1.0)
    print(f'  elastica: x {x:.12f}, y {y:.12f}, tip angle {alpha:.12f}')
    for elements in (2, 4, 8, 16):
        model = LargeDeflectionModel.build(BEAM, elements, 1.0, effects=ON)
        stiffness = model.linear.stiffness.to_dense()
        state = model.initial_state()

        def tip(q):
            state.v = q
            return model.tip_position(state)
        q = np.zeros(model.unknowns)
        for _ in range(300):
            gradient = np.array([(tip(q + e * 1e-6)[1] - tip(q - e * 1e-6)[1]) / 2e-6
                                 for e in np.eye(len(q))])
            q_next = np.linalg.solve(stiffness, BEAM.slenderness * gradient)
            done = np.max(np.abs(q_next - q)) < 1e-12
            q = q_next
            if done:
                break
        p = tip(q)
        print(f'  {elements} elements: x error {p[0] - BEAM.hub_radius - x:.3e}, '
              f'y error {p[1] - y:.3e}')


if __name__ == '__main__':
    main()
