"""
The model interface: a compiled model that is never written, and per-run state.

The split is MuJoCo's mjModel / mjData.  Compiling a method's model
(`methods.compile_model`, which calls the model class's `build`) makes
everything that stays fixed while the time step does (matrices, factors at
rest, the coupling components of the effects that are on); the model is
frozen from then on.  Everything that changes while it runs lives in the
state the model hands out (`initial_state`, `resumed_state`): the hub
angle and the beam's unknowns at two time levels, the step count, the last
torque, and any cache a method keeps (the FD model's factors at the spin
it last refactored at).  So one compiled model can step any number of
states at once: the planner's, a resimulation's and the node's.

Optional hooks (`transition`, `momentum_form`, `finish_held_step`,
`step_rates`) are declared here as None (`held_linear` as True); a model that offers one defines
it in their place, and every model subclasses `ArmModel` so that it
inherits the None of those it does not offer.  model/transition.py asks
them, never `hasattr` or a model's class.

Units are nondimensional (params.NondimensionalBeam): lengths in L, time in
L/c, torque in A E L.  `plant.Plant` converts to SI for the nodes.
"""
from __future__ import annotations

from dataclasses import dataclass
from dataclasses import replace
from typing import Callable
from typing import ClassVar
from typing import Protocol
from typing import runtime_checkable

import numpy as np


@dataclass
class ArmState:
    """What every model's state holds: the hub at two time levels."""

    theta: float
    theta_prev: float
    step: int = 0
    torque: float = 0.0      # hub torque at the previous level, from the last step

    def copy(self) -> 'ArmState':
        return replace(self)


@dataclass(frozen=True)
class BeamMotion:
    """
    A beam's deflection and its rate at points from the clamp to the tip.

    What one model hands another when the node swaps models mid-run: the
    new model samples it wherever its unknowns are, on a smooth curve
    through the points (`at`).  A broken line would do for a picture but
    not for a swap: its kinks are curvature a finer grid reads as strain
    energy the beam never had (docs/robustness.md, issue 28 item 4).
    """

    position: np.ndarray     # units of L, nondecreasing, 0 (clamp) to 1 (tip)
    deflection: np.ndarray
    rate: np.ndarray         # d deflection / dt
    lag: float = 0.0         # how much older `rate` is than `deflection` (model time)
    slope: np.ndarray | None = None        # d deflection / dx where the model has it
    slope_rate: np.ndarray | None = None

    def at(self, x) -> tuple[np.ndarray, np.ndarray]:
        """Deflection and rate at the points x, both at the rate's instant (see `lag`)."""
        deflection, rate = self._curves()
        return deflection(x) - self.lag * rate(x), rate(x)

    def slopes_at(self, x) -> tuple[np.ndarray, np.ndarray]:
        """Slope and its rate at the points x, at the rate's instant."""
        deflection, rate = self._curves()
        return (deflection.derivative()(x) - self.lag * rate.derivative()(x),
                rate.derivative()(x))

    def _curves(self):
        """
        Give the curves through the points: cubic Hermite with the slopes, else a spline.

        The spline is clamped at the root (no slope) and free at the tip (no
        curvature), as the beam is, so its curvature is continuous.
        """
        from scipy.interpolate import CubicHermiteSpline
        from scipy.interpolate import CubicSpline
        x, first = np.unique(self.position, return_index=True)
        if self.slope is not None:
            return (CubicHermiteSpline(x, self.deflection[first], self.slope[first]),
                    CubicHermiteSpline(x, self.rate[first], self.slope_rate[first]))
        ends = ((1, 0.0), (2, 0.0))
        return (CubicSpline(x, self.deflection[first], bc_type=ends),
                CubicSpline(x, self.rate[first], bc_type=ends))


@runtime_checkable
class ArmModel(Protocol):
    """What a compiled model of the arm offers; every simulation method implements it."""

    time_step: float

    @property
    def unknowns(self) -> int:
        """How many beam unknowns a state carries at each level (0 for a rigid arm)."""

    # -- state ------------------------------------------------------------------
    def initial_state(self, theta: float = 0.0) -> ArmState:
        """Hub at `theta` and at rest, beam undeformed."""

    def resumed_state(self, theta: float, rate: float, torque: float,
                      motion: BeamMotion | None = None) -> ArmState:
        """Hub at `theta` turning at `rate`, beam in `motion` (undeformed if None)."""

    # -- stepping -----------------------------------------------------------------
    def step_angle(self, state: ArmState, theta_next: float) -> float:
        """Advance one step with the hub angle prescribed at its end; return the hub torque."""

    def step_torque(self, state: ArmState, torque: float) -> float:
        """Advance one step with the hub torque given; the hub turns freely."""

    # -- outputs ------------------------------------------------------------------
    def tip_deflection(self, state: ArmState) -> float:
        """Deflection of the tip, in the turning frame."""

    def tip_extension(self, state: ArmState) -> float:
        """Axial displacement of the tip (0 unless the model has extension)."""

    def root_moment(self, state: ArmState) -> float:
        """Bending moment at the clamp."""

    def rate(self, state: ArmState) -> float:
        """Hub rate of the step just taken."""

    def time(self, state: ArmState) -> float:
        """Time of the state's present level."""

    def energy(self, state: ArmState) -> float:
        """Kinetic plus strain energy; changed only by the hub's work and damping."""

    def beam_motion(self, state: ArmState) -> BeamMotion:
        """Give the deflection and its rate along the beam, clamp and tip included."""

    def is_finite(self, state: ArmState) -> bool:
        """Tell whether the state is still free of NaN and infinity."""

    def flat_state(self, state: ArmState) -> np.ndarray:
        """Give the beam's unknowns at both levels as one vector (empty for a rigid arm)."""

    def set_flat_state(self, state: ArmState, y: np.ndarray) -> None:
        """Set the beam's unknowns at both levels from a `flat_state` vector."""

    def tip_row(self) -> np.ndarray:
        """Give the row that reads the tip deflection off `flat_state`."""

    # -- what the planner and the accuracy target ask -----------------------------
    def natural_frequencies(self, count: int, spin: float = 0.0, hub: str = 'clamped'
                            ) -> np.ndarray:
        """
        Give the first `count` frequencies of the discrete beam, hub held at rate `spin`.

        The spatial discretisation's, without the time scheme's shift; 0 for a
        mode the spin has made unstable; empty for a model with no beam.
        hub='free': the hub turns freely about `spin` (the torque drive's
        modes, the rigid rotation left out); methods.scene_frequencies
        gives both, labelled, and which one a scene's drive rings.
        """

    def mode_amplitudes(self, state: ArmState, count: int) -> np.ndarray:
        """
        Give the free-vibration amplitude of each of the first `count` modes.

        Of mass-normalised shapes, so that they compare with the exact
        modes' (int Phi^2 = 1); meaningful once the hub is at rest.
        """

    def step_frequencies(self, count: int, spin: float = 0.0) -> np.ndarray:
        """Give `step_frequency` of the first `count` modes at once (fewer on a coarse grid)."""

    def step_frequency(self, mode: int, spin: float = 0.0) -> float:
        """
        Give the frequency at which the model, stepped at its time step, rings `mode`.

        The hub held at the constant rate `spin`; 0 if the mode does not
        oscillate.  This is what a plan for this model must cancel.
        """

    # -- optional hooks (None where a model does not offer one) ----------------
    held_linear: ClassVar[bool] = True
    """
    Whether a held-rate step is an affine map of `flat_state`.

    False (a geometrically nonlinear beam): model/transition.py never takes
    a product of it, whatever the operation count.
    """

    transition: ClassVar[Callable | None] = None
    """
    (rate, state) -> transition.Transition of one held-rate step; None: probed from `step_angle`.

    `state` (or None) is one the map is taken for: the model may use what
    its own steps of it cached, never change what it holds.
    """

    root_row: ClassVar[Callable | None] = None
    """
    () -> the row that reads the root moment off `flat_state` (it is linear there).

    None: model/transition.py reads it off the model's `root_moment` of
    each unit state.
    """

    momentum_form: ClassVar[Callable | None] = None
    """
    (rate) -> (Q, l): the hub momentum at a held rate is y.Q y + l.y + a constant.

    y is `flat_state`.  Its change over held steps is their torques summed
    times the step: a product's impulse (without it the engine takes no
    products).  With it and `finish_held_step` the step that ends a held
    stretch may be a product too; else that step is a plain one.
    """

    finish_held_step: ClassVar[Callable | None] = None
    """(state, previous, change): outputs of a product step from its start and momentum change."""

    step_rates: ClassVar[Callable | None] = None
    """
    (state, pieces) -> mean hub torque: one step made of (duration, rate) pieces held in turn.

    A model that offers it takes a velocity jump inside a step by splitting
    the step there, a piece may be a gauss_legendre.SmoothPiece (a curved
    stretch, at the stage times), and its step torques are means over a
    step; None: a
    step goes to the angle at its end and returns the torque at its start.
    """
