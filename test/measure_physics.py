"""
Print the figures of docs/numerics.md's issue-25 sections (rotary inertia, free-hub modes).

    python test/measure_physics.py

The set-ups of test_model_rotary_inertia.py and test_model_free_modes.py,
printed rather than asserted.
"""
import dataclasses
import math
from pathlib import Path
import sys

sys.path.insert(0, str(Path(__file__).resolve().parent))

from flexbeam_sim.model.effects import Effects  # noqa: E402
from flexbeam_sim.model.fd import FDModel  # noqa: E402
from flexbeam_sim.model.hermite import HermiteModel  # noqa: E402
from flexbeam_sim.model.scene import load_scene  # noqa: E402
import oracles  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
THESIS = load_scene(ROOT / 'config' / 'scenes' / 'thesis.yaml').beam.nondimensional()


def rotary_inertia() -> None:
    print('## in-plane first frequency, rotating Rayleigh beam with stiffening (r0 = 0.125)')
    print('| I* | spin / sqrt(I*) | oracle consistent | thesis form vs consistent '
          '| hermite N=32 consistent | hermite N=32 thesis | fd N=400 consistent |')
    print('|---|---|---|---|---|---|---|')
    for s in (1.0288e-7, 1e-3, 4e-3):
        beam = dataclasses.replace(THESIS, slenderness=s)
        for ratio in (2.0, 8.0, 12.0):
            spin = ratio * math.sqrt(s)
            exact = {form: oracles.rotating_rayleigh_in_plane_frequencies(
                s, spin, beam.hub_radius, 1, form)[0] for form in ('consistent', 'thesis')}
            row = [f'{s:g}', f'{ratio:g}', f'{exact["consistent"]:.8g}',
                   f'{exact["thesis"] / exact["consistent"] - 1:+.3e}']
            for model, n, form in ((HermiteModel, 32, 'consistent'),
                                   (HermiteModel, 32, 'thesis'), (FDModel, 400, 'consistent')):
                effects = Effects(rotary_inertia=True, centrifugal_stiffening=True,
                                  rotary_inertia_form=form)
                w = model.build(beam, n, 1.0, effects=effects).natural_frequencies(1, spin)[0]
                row.append(f'{w / exact[form] - 1:+.2e}')
            print('| ' + ' | '.join(row) + ' |')


def free_modes() -> None:
    print('## first three frequencies (nondimensional), thesis beam; payload scene with its '
          'tip body')
    print('| case | clamped hub | free hub, oracle | hermite N=20 free | fd N=300 free |')
    print('|---|---|---|---|---|')
    payload = load_scene(ROOT / 'config' / 'scenes' / 'payload.yaml').compiled_effects()
    for name, effects in (('thesis beam', Effects()), ('payload scene', payload)):
        free = oracles.free_hub_frequencies(THESIS.slenderness, THESIS.hub_inertia,
                                            THESIS.hub_radius, 3, effects.payload_mass,
                                            effects.payload_inertia)
        hermite = HermiteModel.build(THESIS, 20, 1.0, effects=effects)
        fd = FDModel.build(THESIS, 300, 1.0, effects=effects)
        clamped = hermite.natural_frequencies(3)
        cells = [', '.join(f'{w:.6g}' for w in clamped), ', '.join(f'{w:.6g}' for w in free)]
        for model in (hermite, fd):
            got = model.natural_frequencies(3, hub='free')
            cells.append(', '.join(f'{e:+.1e}' for e in got / free - 1))
        print(f'| {name} | ' + ' | '.join(cells) + ' |')
        print(f'first clamped frequency {clamped[0] / free[0] - 1:+.1%} from the free one')


if __name__ == '__main__':
    rotary_inertia()
    free_modes()
