"""
The sensors between the simulated arm and its published outputs: sampling at run time.

A sensor samples the true state at its own instants (every 1/rate seconds of
simulation time, at the first model step at or after each), draws the noise
for that sample from one seeded stream (a sample's noise is fixed by the
seed and the sample's index, so runs and resimulations agree bit for bit),
and delivers the sample `delay_steps` model steps later; between samples the
last delivered value is held.  Before its delay has passed (at start-up and
after a reset) a delayed sensor reads its initial value: the sample of the
state at that instant.  A rebuilt model (same sensors) changes nothing the
sensors have in flight.  The encoder reports whole counts,
floor(angle / resolution) * resolution.  The hub torque is not measured: it
is the model's, also on the measured topics.

The spec (the scene's `sensors` section) is model/sensors.py's.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass
import math

from flexbeam_sim.model.sensors import check_rate
from flexbeam_sim.model.sensors import SensorSpec
import numpy as np

_BLOCK = 512            # noise draws per refill


@dataclass(frozen=True)
class Measurement:
    hub_angle: float        # rad
    hub_rate: float         # rad/s
    tip_deflection: float   # m


class Sensors:
    """The measurement chain of one scene at one model time step."""

    def __init__(self, spec: SensorSpec, time_step: float, seed: int = 0,
                 source: str = '<scene>', stream: 'Sensors | None' = None):
        """`stream`: sensors whose noise stream these continue (a rebuilt model)."""
        check_rate(spec, time_step, source)
        self.spec = spec
        self.time_step = time_step
        self.period = 1.0 / spec.rate if math.isfinite(spec.rate) else 0.0
        self.resolution = 2.0 * math.pi / spec.counts_per_revolution \
            if spec.counts_per_revolution else 0.0
        self._rng = np.random.default_rng(seed)
        self._draws = np.empty((0, 2))
        self._drawn = 0
        self.samples = 0         # samples taken since the start (the noise index)
        if stream is not None:
            self._rng, self._draws, self._drawn = stream._rng, stream._draws, stream._drawn
            self.samples = stream.samples
        self._history = deque()
        self._next = 0.0

    def restart(self, plant, step: int, time: float) -> None:
        """Forget what is in flight and sample the state now (start, reset)."""
        self._history.clear()
        self._next = time
        self.observe(plant, step, time)

    def resume(self, old: 'Sensors') -> None:
        """Go on with what `old` has in flight and when it samples next (a rebuilt model)."""
        self._history = old._history
        self._next = old._next

    def observe(self, plant, step: int, time: float) -> None:
        """After model step `step` (a count that never goes back), at simulation time `time`."""
        if time < self._next - 1e-6 * self.time_step:
            return
        if self.period:
            self._next = (math.floor(time / self.period + 1e-6) + 1) * self.period
        if self._drawn == len(self._draws):
            self._draws = self._rng.standard_normal((_BLOCK, 2))
            self._drawn = 0
        rate_noise, tip_noise = self._draws[self._drawn]
        self._drawn += 1
        self.samples += 1
        spec = self.spec
        angle = plant.hub_angle
        if self.resolution:
            angle = math.floor(angle / self.resolution) * self.resolution
        history = self._history
        history.append((step, Measurement(
            angle,
            plant.hub_rate + spec.hub_rate.bias + spec.hub_rate.noise * rate_noise,
            plant.tip_deflection + spec.tip_deflection.bias
            + spec.tip_deflection.noise * tip_noise)))
        # keep the newest sample already delivered and those still in flight
        due = step - spec.delay_steps
        while len(history) > 1 and history[1][0] <= due:
            history.popleft()

    def measure(self, step: int) -> Measurement:
        """Return what the sensors deliver after model step `step`."""
        history = self._history
        due = step - self.spec.delay_steps
        while len(history) > 1 and history[1][0] <= due:
            history.popleft()
        return history[0][1]
