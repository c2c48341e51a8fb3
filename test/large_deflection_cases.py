"""The thesis beam and the bent states the large-deflection tests and measurements share."""
from flexbeam_sim.model.base import BeamMotion
from flexbeam_sim.model.effects import Effects
from flexbeam_sim.model.params import load_beam
from flexbeam_sim.paths import default_beam_file
import numpy as np

BEAM_SI = load_beam(default_beam_file())
BEAM = BEAM_SI.nondimensional()
T = BEAM_SI.time_scale
ON = Effects(centrifugal_stiffening=True, large_deflection=True)
LINEAR = Effects(centrifugal_stiffening=True)


def bent(model, tip: float, rate: float = 0.0):
    """Give a state at rest (hub held) bent into the static cantilever shape with `tip`."""
    x = np.linspace(0.0, 1.0, 41)
    shape = 0.5 * tip * (3 * x ** 2 - x ** 3)
    slope = 1.5 * tip * (2 * x - x ** 2)
    zero = np.zeros_like(x)
    return model.resumed_state(0.0, rate, 0.0, BeamMotion(x, shape, zero, slope=slope,
                                                          slope_rate=zero))
