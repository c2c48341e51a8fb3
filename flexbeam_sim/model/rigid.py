"""
The rigid arm: a scene with flexure off has no beam unknowns at all.

tau = It theta'' with It the inertia of hub, undeformed beam and payload.
It implements base.ArmModel with the hub alone: its state is a plain
ArmState, its beam is a straight line and it has no modes.
"""
from __future__ import annotations

from dataclasses import dataclass

from flexbeam_sim.model.base import ArmModel
from flexbeam_sim.model.base import ArmState
from flexbeam_sim.model.base import BeamMotion
import numpy as np

_STRAIGHT = BeamMotion(np.array([0.0, 1.0]), np.zeros(2), np.zeros(2))


@dataclass(frozen=True)
class RigidModel(ArmModel):
    """The arm as one rigid body (see the module docstring)."""

    rigid_inertia: float      # nondimensional, units of rho A L^3
    time_step: float

    @property
    def unknowns(self) -> int:
        return 0

    def initial_state(self, theta: float = 0.0) -> ArmState:
        return ArmState(theta, theta)

    def resumed_state(self, theta: float, rate: float, torque: float,
                      motion: BeamMotion | None = None) -> ArmState:
        # a rigid arm carries no deflection over
        return ArmState(theta, theta - rate * self.time_step, 0, torque)

    def step_angle(self, state: ArmState, theta_next: float) -> float:
        dt = self.time_step
        accel = (theta_next - 2.0 * state.theta + state.theta_prev) / dt ** 2
        torque = self.rigid_inertia * accel
        self._advance(state, theta_next, torque)
        return torque

    def torque_rate(self, state: ArmState, theta_next: float) -> float:
        """Give the hub rate at the level of step_angle's torque (the central one)."""
        return (theta_next - state.theta_prev) / (2.0 * self.time_step)

    def step_torque(self, state: ArmState, torque: float) -> float:
        dt = self.time_step
        theta_next = 2.0 * state.theta - state.theta_prev + dt ** 2 * torque / self.rigid_inertia
        self._advance(state, theta_next, torque)
        return torque

    def step_torque_with(self, state: ArmState, torque: float, hub) -> float:
        """Advance as step_torque with a law at the hub (FDModel.step_torque_with)."""
        compliance = self.time_step ** 2 / self.rigid_inertia
        theta_free = 2.0 * state.theta - state.theta_prev + compliance * torque
        theta_next, _ = hub(state, theta_free, compliance)
        self._advance(state, theta_next, torque)
        return torque

    @staticmethod
    def _advance(state, theta_next, torque):
        state.theta_prev, state.theta = state.theta, theta_next
        state.step += 1
        state.torque = torque

    def tip_deflection(self, state) -> float:
        return 0.0

    def tip_extension(self, state) -> float:
        return 0.0

    def root_moment(self, state) -> float:
        return 0.0

    def rate(self, state) -> float:
        return (state.theta - state.theta_prev) / self.time_step

    def time(self, state) -> float:
        return state.step * self.time_step

    def energy(self, state) -> float:
        return 0.5 * self.rigid_inertia * self.rate(state) ** 2

    def beam_motion(self, state) -> BeamMotion:
        return _STRAIGHT

    def is_finite(self, state) -> bool:
        return bool(np.isfinite(state.theta) and np.isfinite(state.theta_prev))

    def flat_state(self, state) -> np.ndarray:
        return np.zeros(0)

    def set_flat_state(self, state, y: np.ndarray) -> None:
        pass

    def tip_row(self) -> np.ndarray:
        return np.zeros(0)

    def natural_frequencies(self, count: int, spin: float = 0.0, hub: str = 'clamped'
                            ) -> np.ndarray:
        return np.zeros(0)

    def mode_amplitudes(self, state, count: int) -> np.ndarray:
        return np.zeros(0)

    def step_frequencies(self, count: int, spin: float = 0.0) -> np.ndarray:
        return np.zeros(0)

    def step_frequency(self, mode: int, spin: float = 0.0) -> float:
        raise ValueError('a rigid arm has no vibration modes')
