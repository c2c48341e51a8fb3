"""The compile of the finest grid is O(N): no n x n array, no dense eigensolver."""
import tracemalloc

from flexbeam_sim.model import methods
from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.scene import load_scene
import numpy as np
import pytest
from scipy.linalg import eigh

SCENES = ['scenes/thesis.yaml', 'scenes/rayleigh.yaml', 'scenes/coupled.yaml',
          'scenes/fast_spin.yaml', 'scenes/damped.yaml', 'scenes/payload.yaml']


@pytest.mark.parametrize('method', ['fd-staggered', 'hermite'])
@pytest.mark.parametrize('scene', SCENES)
def test_compiling_the_finest_grid_never_forms_a_dense_matrix(scene, method):
    # A dense matrix of the model's n unknowns is 8 n^2 bytes (8 MB for the FD
    # grid of 1000 cells, 128 MB for the Hermite one of 2000); the banded model
    # needs a few kB per unknown.
    loaded = load_scene(scene)
    finest, _ = methods.MAX_GRID_POINTS[method]
    tracemalloc.start()
    try:
        plant = Plant(loaded, finest, 1e-3, method)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    unknowns = plant.model.unknowns
    assert peak < 6e3 * unknowns, f'{scene}: compile peaked at {peak / 1e6:.1f} MB'


@pytest.mark.parametrize('scene', SCENES[:5])
@pytest.mark.parametrize('spin', [0.0, 3e-3])
def test_sparse_modes_match_the_dense_eigensolver(scene, spin):
    loaded = load_scene(scene)
    effects = loaded.compiled_effects(1.0 if loaded.effects.damping_ratio else None)
    model = methods.compile_model(loaded.beam.nondimensional(), 300, 1.0, 'fd-staggered', effects)
    frequency, shapes = methods.fd_modes(model, 3, spin=spin)
    stiffness = model.stiffness.to_dense() + spin ** 2 * model.spin.to_dense()
    w2 = eigh(stiffness, model.mass.to_dense(), eigvals_only=True, subset_by_index=(0, 2))
    # the dense solver loses digits on the lowest modes (K spans 1e16): its residual is the larger
    assert frequency == pytest.approx(np.sqrt(np.maximum(w2, 0.0)), rel=1e-6, abs=1e-12)
    gram = shapes.T @ (model.mass.to_dense() @ shapes)
    assert gram == pytest.approx(np.eye(3), abs=1e-9)
