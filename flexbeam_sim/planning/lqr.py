"""
State feedback on the package's own reduced modal model: LQR with a Kalman observer.

The model is the compiled Hermite beam of the scene (methods.compile_scene)
linearized at rest and reduced to its first `modes` clamped modes
(mass-normalized shapes Phi, frequencies Omega, model.modes): with the
hub angle theta and the modal coordinates q (x = Phi q),

    J0 theta'' + beta.q'' = tau,    q'' + beta theta'' + D q' + Omega^2 q = 0,

beta = Phi^T b the hub's coupling to each mode and D = Phi^T C Phi the
scene's damping.  The spin terms are second order in the rate and left out.
In SI units (time_scale, torque_scale, length) and with the torque held
over each control period it is discretized exactly (zero-order hold).

The law (`LQRLaw`): a discrete LQR gain K on the state error
z - (target, 0, ...), u = clip(-K (z_hat - z_ref)), where z_hat comes from a
steady-state Kalman filter that sees the hub angle and the tip deflection
(the encoder and the strain gauge in a scene with sensors).  The weights
(`Design`) are on the angle error, the tip deflection and the torque.
"""
from __future__ import annotations

from dataclasses import dataclass
from dataclasses import field
import math

from flexbeam_sim.model.methods import compile_scene
import numpy as np
from scipy import linalg


@dataclass(frozen=True)
class Design:
    """The LQR weights, as the scale at which each term costs 1, and the observer's noises."""

    modes: int = 2
    angle_scale: float = 0.01        # rad
    tip_scale: float = 5e-3          # m
    rate_scale: float = 1.0          # rad/s
    tip_rate_scale: float = 3e-2     # m/s: damps the modes
    torque_scale: float = 0.005      # N m
    torque_noise: float = 2e-3       # N m, the observer's process noise on the input
    angle_noise: float = 5e-4        # rad, an encoder's quantization
    tip_noise: float = 1e-3          # m: above the gauge's noise, so a model error is trusted less
    max_torque: float = 0.015        # N m, the command is clipped to it (as pd_controller)


@dataclass(frozen=True)
class ReducedModel:
    """x' = A x + B tau, y = C x with x = (theta, q, theta', q') in SI; y = (theta, tip)."""

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    frequencies: np.ndarray          # rad/s, the modes kept
    period: float                    # s, of the discretization
    ad: np.ndarray = field(repr=False, default=None)
    bd: np.ndarray = field(repr=False, default=None)


def reduced_model(scene, period: float, modes: int = 3, grid_points: int = 20,
                  frequency_factor: float = 1.0) -> ReducedModel:
    """
    Give the scene's arm reduced to `modes` modes, discretized at `period` s.

    `frequency_factor` scales every mode's frequency (a model of a beam
    that is that much stiffer, for robustness checks).
    """
    if not (isinstance(modes, int) and modes >= 1):
        raise ValueError(f'modes must be an integer >= 1, got {modes!r}')
    if not (math.isfinite(period) and period > 0):
        raise ValueError(f'period must be positive, got {period!r}')
    beam = scene.beam
    model = compile_scene(scene, grid_points, 1e-3 / beam.time_scale, 'hermite')
    omega, shapes = model.modes(modes)
    omega = omega * frequency_factor
    beta = shapes.T @ model.coupling
    damp = np.zeros((modes, modes))
    if model.damping is not None:
        damp = shapes.T @ model.damping.to_dense() @ shapes
    n = modes + 1
    mass = np.eye(n)
    mass[0, 0] = model.rigid_inertia
    mass[0, 1:] = mass[1:, 0] = beta
    stiff = np.diag(np.concatenate([[0.0], omega ** 2]))
    drag = np.zeros((n, n))
    drag[1:, 1:] = damp
    t = beam.time_scale
    mass_inv = np.linalg.inv(mass)
    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = np.eye(n)
    a[n:, :n] = -mass_inv @ stiff / t ** 2
    a[n:, n:] = -mass_inv @ drag / t
    b = np.zeros((2 * n, 1))
    b[n:, 0] = mass_inv[:, 0] / (t ** 2 * beam.torque_scale)
    c = np.zeros((2, 2 * n))
    c[0, 0] = 1.0
    tip_row = np.zeros(model.unknowns)
    tip_row[model.deflection_index[-1]] = 1.0
    c[1, 1:n] = beam.length * (tip_row @ shapes)
    block = np.zeros((2 * n + 1, 2 * n + 1))
    block[:2 * n, :2 * n], block[:2 * n, 2 * n:] = a, b
    exp = linalg.expm(block * period)
    return ReducedModel(a, b, c, omega / t, period, exp[:2 * n, :2 * n], exp[:2 * n, 2 * n:])


def lqr_gain(model: ReducedModel, design: Design) -> np.ndarray:
    """
    Give the LQR gain K (1 x states) of the design's weights.

    Solved in continuous time: at a control period far below the modes'
    periods the discrete Riccati equation's pencil is too ill-conditioned
    for scipy's solver, and the continuous gain is the discrete one's limit
    (the closed loop is checked on the discrete model: test_planning_lqr.py).
    """
    n = model.ad.shape[0] // 2
    weights = np.zeros(model.ad.shape)
    weights[0, 0] = design.angle_scale ** -2
    weights += np.outer(model.c[1], model.c[1]) / design.tip_scale ** 2
    weights[n, n] += design.rate_scale ** -2
    tip_rate = np.concatenate([np.zeros(n), model.c[1, :n]])
    weights += np.outer(tip_rate, tip_rate) / design.tip_rate_scale ** 2
    r = np.array([[design.torque_scale ** -2]])
    p = linalg.solve_continuous_are(model.a, model.b, weights, r)
    return np.linalg.solve(r, model.b.T @ p)


def observer_gain(model: ReducedModel, design: Design) -> np.ndarray:
    """Give the steady-state Kalman gain L (states x 2) of the measurement update."""
    process = (model.bd @ model.bd.T) * design.torque_noise ** 2 \
        + 1e-12 * np.eye(model.ad.shape[0])
    noise = np.diag([design.angle_noise ** 2, design.tip_noise ** 2])
    p = linalg.solve_discrete_are(model.ad.T, model.c.T, process, noise)
    return p @ model.c.T @ np.linalg.inv(model.c @ p @ model.c.T + noise)


def closed_loop(model: ReducedModel, gain: np.ndarray, observer: np.ndarray) -> np.ndarray:
    """
    Give the discrete closed loop of plant and observer on (x, x_hat), unclipped.

    The observer corrects the predicted state with the new measurement, then
    the law acts on the corrected estimate (as `LQRLaw.torque`).
    """
    ad, bd, c = model.ad, model.bd, model.c
    size = len(ad)
    # x_hat_k = (I - L C)(Ad x_hat_{k-1} + Bd u_{k-1}) + L C x_k, u = -K x_hat
    correct = np.eye(size) - observer @ c
    plant_rows = np.hstack([ad, -bd @ gain])
    observer_rows = np.hstack([observer @ c @ ad,
                               correct @ (ad - bd @ gain) - observer @ c @ bd @ gain])
    return np.vstack([plant_rows, observer_rows])


def reference(angle: float, duration: float, t: float) -> tuple[float, float, float]:
    """
    Give the rest-to-rest reference angle, rate and acceleration at t: a quintic over `duration`.

    duration 0 is a step to `angle` at once.
    """
    if duration <= 0.0 or t >= duration:
        return angle, 0.0, 0.0
    s = max(t, 0.0) / duration
    return (angle * s ** 3 * (10.0 - 15.0 * s + 6.0 * s * s),
            angle * 30.0 * s * s * (1.0 - s) ** 2 / duration,
            angle * 60.0 * s * (1.0 - s) * (1.0 - 2.0 * s) / duration ** 2)


class LQRLaw:
    """
    The controller: call `torque(angle, tip_deflection)` once per control period.

    It tracks `reference(target_angle, duration, t)` from its reset, with
    the rigid arm's torque for the reference's acceleration fed forward,
    and the LQR on the error of the estimate from the reference state.  It
    keeps the observer's estimate and the last torque it sent; `reset` puts
    the estimate at rest at `angle` and the clock at 0.  The rate is not
    used (the observer estimates it), so a noisy tachometer does not enter.
    """

    def __init__(self, scene, period: float, target_angle: float, duration: float = 0.0,
                 design: Design = Design(), grid_points: int = 20):
        self.design = design
        self.model = reduced_model(scene, period, design.modes, grid_points)
        self.gain = lqr_gain(self.model, design)
        self.observer = observer_gain(self.model, design)
        self.target_angle = float(target_angle)
        self.duration = float(duration)
        beam = scene.beam
        self.inertia = compile_scene(scene, grid_points, 1e-3 / beam.time_scale,
                                     'hermite').rigid_inertia \
            * beam.torque_scale * beam.time_scale ** 2         # kg m^2, the rigid arm's
        self.reset()

    def reset(self, angle: float = 0.0) -> None:
        self.estimate = np.zeros(self.model.ad.shape[0])
        self.estimate[0] = angle
        self.start = angle
        self.last = 0.0
        self.steps = 0
        self._started = False
        self._sample = None

    def torque(self, angle: float, tip_deflection: float, rate: float | None = None) -> float:
        """Give the N m to hold over the next period, from this period's measurement."""
        m = self.model
        if self._started:
            self.estimate = m.ad @ self.estimate + m.bd[:, 0] * self.last
        self._started = True
        measured = np.array([angle, tip_deflection])
        if self._sample is None or not np.array_equal(measured, self._sample):
            # a sample-and-hold sensor repeats its value: only a new sample corrects
            self.estimate = self.estimate + self.observer @ (measured - m.c @ self.estimate)
            self._sample = measured
        n = len(self.estimate) // 2
        angle_ref, rate_ref, accel_ref = reference(self.target_angle - self.start, self.duration,
                                                   self.steps * m.period)
        self.steps += 1
        error = self.estimate.copy()
        error[0] -= self.start + angle_ref
        error[n] -= rate_ref
        torque = self.inertia * accel_ref - float((self.gain @ error)[0])
        limit = self.design.max_torque
        self.last = max(-limit, min(limit, torque))
        return self.last

    def act(self, observation) -> np.ndarray:
        """Give FlexBeam-v0's torque action for its observation (angle, rate, tip, target)."""
        self.target_angle = float(observation[3])
        return np.array([self.torque(float(observation[0]), float(observation[2]))])
