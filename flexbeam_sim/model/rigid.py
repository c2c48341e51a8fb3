"""The rigid arm: a scene with flexure off has no beam unknowns at all.

tau = It theta'' with It the inertia of hub, undeformed beam and payload.
It keeps the FD model's interface (state with two levels of the hub angle,
an empty deflection) so the plant and the nodes drive either alike.
"""
from __future__ import annotations

from dataclasses import dataclass

from flexbeam_sim.model.fd import FDState
import numpy as np


@dataclass(frozen=True)
class RigidModel:
    rigid_inertia: float      # nondimensional, units of rho A L^3
    time_step: float
    grid = None               # no beam to draw or interpolate
    n_bending = 0

    def initial_state(self, theta: float = 0.0) -> FDState:
        return FDState(theta, theta, np.zeros(0), np.zeros(0))

    def step_angle(self, state: FDState, theta_next: float) -> float:
        dt = self.time_step
        accel = (theta_next - 2.0 * state.theta + state.theta_prev) / dt ** 2
        torque = self.rigid_inertia * accel
        self._advance(state, theta_next, torque)
        return torque

    def step_torque(self, state: FDState, torque: float) -> float:
        dt = self.time_step
        theta_next = 2.0 * state.theta - state.theta_prev + dt ** 2 * torque / self.rigid_inertia
        self._advance(state, theta_next, torque)
        return torque

    @staticmethod
    def _advance(state, theta_next, torque):
        state.theta_prev, state.theta = state.theta, theta_next
        state.step += 1
        state.torque = torque

    def deflection(self, state):
        return state.v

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
