"""
The arm in SI units: a compiled model and its state, stepped one Δt at a time.

This is what the ROS nodes drive.  It converts SI commands and outputs to
the nondimensional units the model (any base.ArmModel) works in, and holds
the one state it steps.
"""
from __future__ import annotations

import math

from flexbeam_sim.model.actuator import ArmDrive
from flexbeam_sim.model.gauss_legendre import SmoothPiece
from flexbeam_sim.model.methods import compile_scene
from flexbeam_sim.model.methods import DEFAULT_METHOD
from flexbeam_sim.model.params import BeamParameters
from flexbeam_sim.model.scene import Scene
from flexbeam_sim.model.sensors import check_rate
import numpy as np

VALIDITY_LIMIT = 0.10   # |tip deflection| / L beyond which the linear model is not trusted


class Plant:
    """`scene` is a scene.Scene, or BeamParameters for the thesis's simple flexure."""

    def __init__(self, scene: Scene | BeamParameters, grid_points: int = 20,
                 time_step: float = 1e-3, method: str = DEFAULT_METHOD):
        if not (isinstance(time_step, (int, float)) and math.isfinite(time_step)
                and time_step > 0):
            raise ValueError(f'time_step must be a positive number of seconds, got {time_step!r}')
        if isinstance(scene, BeamParameters):
            scene = Scene.from_beam(scene)
        if scene.sensors is not None:     # refused here, so a rebuild is refused before it applies
            check_rate(scene.sensors, float(time_step), scene.source)
        self.scene = scene
        self.beam = scene.beam
        self.time_step = float(time_step)
        self.grid_points = grid_points
        self.method = method
        self.model = compile_scene(scene, grid_points, time_step / scene.beam.time_scale, method)
        self.state = self.model.initial_state()
        self.motor = None
        if scene.hub_friction is not None or scene.actuator is not None:
            # compiled in: commands pass the motor and the friction; absent, they do not
            self.motor = ArmDrive(self, scene.hub_friction, scene.actuator)
            self.step_velocity = self.motor.step_velocity
            self.step_angle = self.motor.step_angle
            self.step_torque = self.motor.step_torque

    # -- commands -----------------------------------------------------------------
    def step_velocity(self, rate: float) -> None:
        """Hold the hub rate `rate` (rad/s) over the next step."""
        self.step_angle(self.state.theta + rate * self.time_step)

    def step_angle(self, theta_next: float) -> None:
        """Prescribe the hub angle (rad) at the end of the next step."""
        self.model.step_angle(self.state, float(theta_next))

    @property
    def splits_steps(self) -> bool:
        """Whether a step can hold several rates in turn (`step_rates`)."""
        return self.motor is None and self.model.step_rates is not None

    def step_rates(self, pieces) -> None:
        """
        Hold the hub at each (duration s, rate rad/s) of `pieces` in turn: one step.

        A piece may be a gauss_legendre.SmoothPiece instead (SI units): the
        hub follows its motion, given at the stage times.
        """
        scale = self.beam.time_scale
        self.model.step_rates(self.state, [
            piece.scaled(scale) if isinstance(piece, SmoothPiece)
            else (piece[0] / scale, piece[1] * scale) for piece in pieces])

    def step_torque(self, torque: float) -> None:
        """Apply the hub torque `torque` (N m) over the next step; the hub turns freely."""
        self.model.step_torque(self.state, torque / self.beam.torque_scale)

    # -- state ----------------------------------------------------------------------
    def reset(self) -> None:
        self.state = self.model.initial_state()
        if self.motor is not None:
            self.motor.reset()

    # -- outputs (SI) ---------------------------------------------------------------
    @property
    def time(self) -> float:
        return self.state.step * self.time_step

    @property
    def hub_angle(self) -> float:
        return self.state.theta

    @property
    def hub_rate(self) -> float:
        return (self.state.theta - self.state.theta_prev) / self.time_step

    @property
    def hub_torque(self) -> float:
        """
        Torque at the hub over the last step (N m): what the motor delivered.

        With hub friction, also what it spent on the friction.
        """
        return self.state.torque * self.beam.torque_scale

    @property
    def friction_torque(self) -> float:
        """Friction torque on the hub over the last step (N m), 0 without friction."""
        return 0.0 if self.motor is None else self.motor.friction_torque

    @property
    def tip_deflection(self) -> float:
        return self.model.tip_deflection(self.state) * self.beam.length

    @property
    def root_moment(self) -> float:
        return self.model.root_moment(self.state) * self.beam.torque_scale

    @property
    def tip_extension(self) -> float:
        """Axial displacement of the tip (m), 0 unless the scene has extension."""
        return self.model.tip_extension(self.state) * self.beam.length

    @property
    def energy(self) -> float:
        return self.model.energy(self.state) * self.beam.torque_scale

    def beam_shape(self) -> tuple[np.ndarray, np.ndarray]:
        """Distance from the clamp and deflection (m), clamp and tip included."""
        motion = self.model.beam_motion(self.state)
        return motion.position * self.beam.length, motion.deflection * self.beam.length

    def validity(self) -> str | None:
        """
        None while the model can be trusted, else what is wrong.

        O(1): it runs every step.  A non-finite value anywhere in the beam
        reaches the tip within a step (every solve couples all unknowns), so
        the tip and the hub angle stand for the whole state.
        """
        tip = self.model.tip_deflection(self.state)
        if abs(tip) <= VALIDITY_LIMIT and math.isfinite(self.state.theta):
            return None
        if not (math.isfinite(tip) and math.isfinite(self.state.theta)):
            return 'state is not finite'
        return (f'tip deflection {abs(tip):.1%} of the beam length exceeds the '
                f'{VALIDITY_LIMIT:.0%} validity limit of the linear model')
