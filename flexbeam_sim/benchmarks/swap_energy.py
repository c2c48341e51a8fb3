"""
How much a run-time model swap changes the arm's energy (issue 28, item 4).

The swap the node makes (sim/rebuild.py's build, then Engine.replace_plant),
without ROS.  The thesis arm is commanded 0.02 rad/s from rest; at 0.3 s
the model is swapped, and the beam's energy (the arm's less the rigid arm's
at the hub rate) is compared before and after, beside the energy a run of
the new model alone has at that instant.  Then the issue's sequence:
N = 40 at 1 us, N = 400, time step 2 ms, 0.1 ms, 0.01 s apart, with the whole
arm's energy after each swap and 0.01 s after the last.

    python -m flexbeam_sim.benchmarks.swap_energy
"""
from __future__ import annotations

from flexbeam_sim.model.methods import METHODS
from flexbeam_sim.model.scene import DEFAULT_SCENE
from flexbeam_sim.sim import rebuild
from flexbeam_sim.sim.engine import Engine
from flexbeam_sim.sim.engine import Limits
from flexbeam_sim.sim.engine import VELOCITY

BASE = {'scene': DEFAULT_SCENE, 'accuracy_target': 0.0, 'max_velocity': 0.0, 'max_torque': 0.0}
CHANGES = [((20, 1e-4), (80, 1e-4)), ((80, 1e-4), (20, 1e-4)),
           ((40, 1e-4), (160, 1e-4)), ((160, 1e-4), (40, 1e-4)),
           ((20, 1e-4), (20, 2e-3)), ((20, 2e-3), (20, 1e-4)), ((40, 1e-5), (40, 2e-3))]


def _build(method, grid_points, time_step):
    return rebuild.build({**BASE, 'method': method, 'grid_points': grid_points,
                          'time_step': time_step})


def _engine(method, grid_points, time_step, until):
    engine = Engine(_build(method, grid_points, time_step)[0], Limits(0.0, 0.0))
    engine.command(VELOCITY, 0.02)
    while engine.time < until - 1e-12:
        if not engine.step():
            raise RuntimeError(engine.fault)
    return engine


def beam_energy(plant) -> float:
    """Give the arm's energy less the rigid arm's at the hub rate (J)."""
    return plant.energy - 0.5 * plant.scene.rigid_inertia * plant.hub_rate ** 2


def main() -> None:
    print('| method | change | beam energy before, J | after, J | jump | the new model run '
          'alone |')
    print('|---|---|---|---|---|---|')
    for method in METHODS:
        for (na, dta), (nb, dtb) in CHANGES:
            engine = _engine(method, na, dta, 0.3)
            alone = beam_energy(_engine(method, nb, dtb, 0.3).plant)
            before = beam_energy(engine.plant)
            engine.replace_plant(*_build(method, nb, dtb))
            after = beam_energy(engine.plant)
            print(f'| {method} | N {na} -> {nb}, dt {dta:g} -> {dtb:g} s | {before:.6g} | '
                  f'{after:.6g} | {after / before - 1:+.2e} | {alone / before - 1:+.2e} |')
    print()
    print('| method | to N = 400 | to 2 ms | to 0.1 ms | 0.01 s later |')
    print('|---|---|---|---|---|')
    for method in METHODS:
        engine = _engine(method, 40, 1e-6, 0.02)
        cells = []
        for grid_points, time_step in ((400, 1e-6), (400, 2e-3), (400, 1e-4)):
            before = engine.plant.energy
            if not engine.fault:
                engine.replace_plant(*_build(method, grid_points, time_step))
            cells.append(f'{before:.4g} -> {engine.plant.energy:.4g} J')
            until = engine.time + 0.01
            while engine.time < until - 1e-12 and engine.step():
                pass
        cells.append(f'{engine.plant.energy:.4g} J' + (f' (fault: {engine.fault})'
                                                       if engine.fault else ''))
        print(f'| {method} | ' + ' | '.join(cells) + ' |')


if __name__ == '__main__':
    main()
