"""
State feedback on the package's own reduced modal model: LQR with a robust Kalman observer.

The model is the compiled Hermite beam of the scene (methods.compile_scene)
linearized at rest and reduced to its first `modes` clamped modes
(mass-normalized shapes Phi, frequencies Omega, model.modes): with the
hub angle theta and the modal coordinates q (x = Phi q),

    J0 theta'' + beta.q'' = tau,    q'' + beta theta'' + D q' + Omega^2 q = 0,

beta = Phi^T b the hub's coupling to each mode and D = Phi^T C Phi the
scene's damping.  The spin terms are second order in the rate and left out.
In SI units (time_scale, torque_scale, length) and with the torque held
over each control period it is discretized exactly (zero-order hold).

The law (`LQRLaw`): an LQR gain K on the state error z - (target, 0, ...),
u = clip(-K (z_hat - z_ref)), where z_hat comes from a steady-state Kalman
filter that sees the hub angle and the tip deflection (the encoder and the
strain gauge in a scene with sensors).  The weights (`Design`) are on the
angle error, the tip deflection and the torque.

Robust to a frequency error: the filter's process noise holds, besides the
torque, each mode's stiffness error at `frequency_tolerance` (a real beam
is never the model's), so it follows the measured tip rather than its
model's phase of the modes; it corrects at the sensors' own sample period
and delay (the scene's `sensors`).  Where those are slow, the command
goes through a low-pass the gain is designed with (`Design.roll_off`), so
the held corrections feed the modes near the samples' Nyquist rate less.
`closed_loop` gives the loop of the law with another plant (a beam 10 %
softer or stiffer, more modes) for checking its stability
(test_planning_lqr.py).
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from dataclasses import field
import math

from flexbeam_sim.model.methods import compile_scene
from flexbeam_sim.model.sensors import SensorSpec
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
    # the observer's model error: every mode's frequency known to within this
    # fraction, acting on a vibration of `vibration_scale` m at the tip
    frequency_tolerance: float = 0.1
    vibration_scale: float = 1e-2    # m
    angle_noise: float = 5e-4        # rad, an encoder's quantization
    tip_noise: float = 1e-4          # m, a strain gauge's
    max_torque: float = 0.015        # N m, the command is clipped to it (as pd_controller)
    # Hz: the command through a first-order low-pass of this corner, which the
    # gain is designed with (0: none); it keeps the loop off the modes near
    # a slow sensor's Nyquist rate
    roll_off: float = 0.0


# The design for a scene with sensors (sampled, delayed, a truncating encoder,
# a noisy gauge): their errors are not white, so the observer leans on them
# less, and the command is rolled off well below the samples' Nyquist rate,
# near which the held corrections feed the beam's third mode
# (docs/controllers.md, the runs).
SENSED = {'angle_noise': 3e-3, 'tip_noise': 5e-4, 'vibration_scale': 2e-2, 'roll_off': 5.0}


def design_for(scene) -> Design:
    """Give the default design for the scene: `SENSED`'s observer where it has sensors."""
    return Design(**SENSED) if scene.sensors is not None else Design()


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


def _hold(a: np.ndarray, b: np.ndarray, period: float) -> tuple[np.ndarray, np.ndarray]:
    """Give exp(A T) and the input matrix of an input held over T (zero-order hold)."""
    size, inputs = b.shape
    block = np.zeros((size + inputs, size + inputs))
    block[:size, :size], block[:size, size:] = a, b
    exp = linalg.expm(block * period)
    return exp[:size, :size], exp[:size, size:]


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
    ad, bd = _hold(a, b, period)
    return ReducedModel(a, b, c, omega / t, period, ad, bd)


def lqr_gain(model: ReducedModel, design: Design) -> np.ndarray:
    """
    Give the LQR gain K (1 x states + 1) of the design's weights.

    The last column is on the low-pass's output (the torque applied), for
    a model that has the design's roll-off before the arm; 0 without one.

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
    if design.roll_off <= 0.0:
        p = linalg.solve_continuous_are(model.a, model.b, weights, r)
        return np.hstack([np.linalg.solve(r, model.b.T @ p), [[0.0]]])
    corner = 2.0 * math.pi * design.roll_off
    size = 2 * n + 1
    a = np.zeros((size, size))
    a[:2 * n, :2 * n], a[:2 * n, 2 * n:] = model.a, model.b
    a[2 * n, 2 * n] = -corner
    b = np.zeros((size, 1))
    b[2 * n, 0] = corner
    q = np.zeros((size, size))
    q[:2 * n, :2 * n] = weights
    p = linalg.solve_continuous_are(a, b, q, r)
    return np.linalg.solve(r, b.T @ p)


def process_noise(model: ReducedModel, design: Design) -> np.ndarray:
    """
    Give the observer's process noise covariance over one control period.

    Besides the unknown part of the torque, each mode's frequency error:
    a stiffness off by ((1 + tolerance)^2 - 1) Omega_i^2 is a modal force
    proportional to q_i, taken as a noise of the size it has at a tip
    vibration of `vibration_scale` (a Kalman filter that expects it trusts
    the measurements over its model's phase of the modes).
    """
    n = model.ad.shape[0] // 2
    error = (1.0 + design.frequency_tolerance) ** 2 - 1.0
    tips = np.abs(model.c[1, 1:n])
    # the stiffness columns of A, each for a modal coordinate of that tip amplitude
    forces = model.a[:, 1:n] * error * design.vibration_scale / np.where(tips > 0, tips, 1.0)
    _, held = _hold(model.a, np.hstack([model.b, forces]), model.period)
    held[:, 0] *= design.torque_noise
    return held @ held.T + 1e-12 * np.eye(2 * n)


def observer_gain(model: ReducedModel, design: Design, sample_steps: int = 1) -> np.ndarray:
    """
    Give the steady-state Kalman gain L (states x 2) of the measurement update.

    The measurement comes every `sample_steps` control periods (a sensor
    slower than the control loop): the gain is the one of that sample period.
    """
    one = process_noise(model, design)
    process = np.zeros_like(one)
    power = np.eye(len(one))
    for _ in range(sample_steps):
        process += power @ one @ power.T
        power = model.ad @ power
    noise = np.diag([design.angle_noise ** 2, design.tip_noise ** 2])
    p = linalg.solve_discrete_are(power.T, model.c.T, process, noise)
    return p @ model.c.T @ np.linalg.inv(model.c @ p @ model.c.T + noise)


def closed_loop(plant: ReducedModel, law: 'LQRLaw') -> np.ndarray:
    """
    Give the loop of `plant` and `law` over one of its sample periods, unclipped.

    The state is the plant's and the law's estimate over the last `delay`+1
    control periods, then the torque applied over the last period; the law
    predicts every period and corrects with a
    sample of the plant `delay` periods old every `sample_steps` (as
    `LQRLaw.torque`).  Stable when every eigenvalue is inside the unit
    circle.  `plant` may be another model than the law's (a beam of another
    stiffness, more modes).
    """
    m = law.model
    d, sp, sm = law.delay, len(plant.ad), len(m.ad)
    blocks = d + 1
    size = blocks * (sp + sm) + 1
    f = size - 1        # the torque applied over the last period (the low-pass's output)

    def x(j):           # the plant's state j periods after the oldest kept
        return slice(j * sp, (j + 1) * sp)

    def h(j):           # the estimate j periods after the oldest kept
        return slice(blocks * sp + j * sm, blocks * sp + (j + 1) * sm)

    step = np.zeros((size, size))      # one period of the torque applied, and the prediction
    for j in range(d):
        step[x(j), x(j + 1)] = np.eye(sp)
        step[h(j), h(j + 1)] = np.eye(sm)
    step[x(d), x(d)] = plant.ad
    step[x(d), f] = plant.bd[:, 0]
    step[h(d), h(d)] = m.ad
    step[h(d), f] = m.bd[:, 0]
    step[f, f] = 1.0
    correct = np.eye(size)             # a sample of the plant `delay` periods old
    innovation = np.zeros((2, size))
    innovation[:, x(0)] = plant.c
    innovation[:, h(0)] = -m.c
    power = np.eye(sm)
    for j in range(blocks):
        correct[h(j)] += power @ law.observer @ innovation
        power = m.ad @ power
    # the next torque: the gain on the newest estimate and the applied torque, low-passed
    update = np.eye(size)
    update[f, h(d)] = -(1.0 - law.alpha) * law.gain[0, :sm]
    update[f, f] = law.alpha - (1.0 - law.alpha) * law.gain[0, sm]
    between = update @ step
    return update @ correct @ step @ np.linalg.matrix_power(between, law.sample_steps - 1)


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
    keeps the observer's estimates of the last `delay`+1 periods and the
    last torque it sent; `reset` puts the estimate at rest at `angle` and
    the clock at 0.  The rate is not used (the observer estimates it), so a
    noisy tachometer does not enter.

    The scene's sensors set the observer's timing: a sample every
    `sample_steps` control periods, `delay` periods old when it arrives
    (its delay_steps at the simulator's `time_step`, s); the correction is
    made at the sample's instant and carried to now through the model.  An
    encoder's count is read at its middle (the sensor truncates).
    """

    def __init__(self, scene, period: float, target_angle: float, duration: float = 0.0,
                 design: Design | None = None, grid_points: int = 20, time_step: float = 1e-3):
        design = design_for(scene) if design is None else design
        self.design = design
        self.model = reduced_model(scene, period, design.modes, grid_points)
        spec = scene.sensors or SensorSpec()
        self.sample_steps = 1 if not math.isfinite(spec.rate) \
            else max(1, round(1.0 / (spec.rate * period)))
        self.delay = round(spec.delay_steps * time_step / period)
        self.half_count = math.pi / spec.counts_per_revolution \
            if spec.counts_per_revolution else 0.0
        self.gain = lqr_gain(self.model, design)
        self.alpha = math.exp(-2.0 * math.pi * design.roll_off * period) \
            if design.roll_off > 0.0 else 0.0       # the low-pass over one period
        self.observer = observer_gain(self.model, design, self.sample_steps)
        self._carry = [np.linalg.matrix_power(self.model.ad, j) @ self.observer
                       for j in range(self.delay + 1)]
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
        self._history = deque([self.estimate], maxlen=self.delay + 1)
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
            self._history.append(self.estimate)
        self._started = True
        measured = np.array([angle + self.half_count, tip_deflection])
        if self._sample is None or not np.array_equal(measured, self._sample):
            # a sample-and-hold sensor repeats its value: only a new sample corrects,
            # the estimate at its instant and every one since
            innovation = measured - m.c @ self._history[0]
            for j, carry in enumerate(self._carry[:len(self._history)]):
                self._history[j] = self._history[j] + carry @ innovation
            self.estimate = self._history[-1]
            self._sample = measured
        n = len(self.estimate) // 2
        angle_ref, rate_ref, accel_ref = reference(self.target_angle - self.start, self.duration,
                                                   self.steps * m.period)
        self.steps += 1
        error = self.estimate.copy()
        error[0] -= self.start + angle_ref
        error[n] -= rate_ref
        feedforward = self.inertia * accel_ref
        command = feedforward - float(self.gain[0, :-1] @ error) \
            - float(self.gain[0, -1]) * (self.last - feedforward)
        torque = self.alpha * self.last + (1.0 - self.alpha) * command
        limit = self.design.max_torque
        self.last = max(-limit, min(limit, torque))
        return self.last

    def act(self, observation) -> np.ndarray:
        """Give FlexBeam-v0's torque action for its observation (angle, rate, tip, target)."""
        self.target_angle = float(observation[3])
        return np.array([self.torque(float(observation[0]), float(observation[2]))])
