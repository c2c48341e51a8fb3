"""
The sensors between the simulated arm and its published outputs.

The scene section (SI units; every part optional, all off by default):

    seed: 7                          # top level: the noise's seed (default 0)
    sensors:
      rate: 250.0                    # Hz, sample-and-hold (absent: every model step)
      delay_steps: 2                 # transport delay, model steps (absent: 0)
      hub_angle: {counts_per_revolution: 4096}     # encoder quantization
      hub_rate: {noise: 0.005, bias: 0.001}        # rad/s: standard deviation, offset
      tip_deflection: {noise: 2.0e-5, bias: 0.0}   # m (a strain gauge)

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
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass
import math

from flexbeam_sim.model.params import ParameterError
from flexbeam_sim.model.params import reject_unknown
import numpy as np

FIELDS = ('rate', 'delay_steps', 'hub_angle', 'hub_rate', 'tip_deflection')
NOISY = ('hub_rate', 'tip_deflection')
# Samples older than the delay are dropped, so the history the sensors keep
# (their horizon) is the delay itself; this bounds it to what a recording of
# the outputs could still show as a delay rather than as a different run.
MAX_DELAY_STEPS = 100_000
_BLOCK = 512            # noise draws per refill


@dataclass(frozen=True)
class Noise:
    noise: float = 0.0    # standard deviation
    bias: float = 0.0


@dataclass(frozen=True)
class SensorSpec:
    rate: float = math.inf               # Hz; inf: every model step
    delay_steps: int = 0
    counts_per_revolution: int = 0       # 0: the angle is not quantized
    hub_rate: Noise = Noise()
    tip_deflection: Noise = Noise()

    def describe(self) -> str:
        parts = []
        if self.counts_per_revolution:
            parts.append(f'{self.counts_per_revolution} count encoder')
        if self.hub_rate != Noise() or self.tip_deflection != Noise():
            parts.append('noisy rate and tip')
        if self.delay_steps:
            parts.append(f'{self.delay_steps} step delay')
        if math.isfinite(self.rate):
            parts.append(f'sampled at {self.rate:g} Hz')
        return 'sensors: ' + (', '.join(parts) or 'ideal')


def sensors_from_mapping(section, source: str) -> SensorSpec:
    """Read the scene's `sensors` section; refusals name the field and the file."""
    if not isinstance(section, dict):
        raise ParameterError(f"{source}: sensors must be a mapping of {', '.join(FIELDS)}")
    reject_unknown(section, FIELDS, 'sensors', source)
    values = {}
    if 'rate' in section:
        rate = section['rate']
        if isinstance(rate, bool) or not isinstance(rate, (int, float)) \
                or not math.isfinite(rate) or rate <= 0:
            raise ParameterError(f'{source}: sensors.rate must be a finite number of Hz > 0, '
                                 f'got {rate!r}')
        values['rate'] = float(rate)
    if 'delay_steps' in section:
        delay = section['delay_steps']
        if isinstance(delay, bool) or not isinstance(delay, int) or delay < 0:
            raise ParameterError(f'{source}: sensors.delay_steps must be a whole number >= 0, '
                                 f'got {delay!r}')
        if delay > MAX_DELAY_STEPS:
            raise ParameterError(f'{source}: sensors.delay_steps {delay} is longer than the '
                                 f'{MAX_DELAY_STEPS} steps of history the sensors keep')
        values['delay_steps'] = delay
    if 'hub_angle' in section:
        encoder = section['hub_angle']
        if not isinstance(encoder, dict):
            raise ParameterError(f'{source}: sensors.hub_angle must be a mapping with '
                                 'counts_per_revolution')
        reject_unknown(encoder, ('counts_per_revolution',), 'sensors.hub_angle', source)
        counts = encoder.get('counts_per_revolution', 0)
        if isinstance(counts, bool) or not isinstance(counts, int) or counts < 0:
            raise ParameterError(f'{source}: sensors.hub_angle.counts_per_revolution must be a '
                                 f'whole number >= 0 (0: not quantized), got {counts!r}')
        values['counts_per_revolution'] = counts
    for name in NOISY:
        if name in section:
            values[name] = _noise(section[name], f'sensors.{name}', source)
    return SensorSpec(**values)


def _noise(section, prefix, source) -> Noise:
    if not isinstance(section, dict):
        raise ParameterError(f'{source}: {prefix} must be a mapping with noise and bias')
    reject_unknown(section, ('noise', 'bias'), prefix, source)
    values = {}
    for name, minimum in (('noise', 0.0), ('bias', -math.inf)):
        value = section.get(name, 0.0)
        if isinstance(value, bool) or not isinstance(value, (int, float)) \
                or not math.isfinite(value) or value < minimum:
            bound = ' >= 0' if minimum == 0.0 else ''
            raise ParameterError(f'{source}: {prefix}.{name} must be a finite number{bound}, '
                                 f'got {value!r}')
        values[name] = float(value)
    return Noise(**values)


def seed_from(value, source: str) -> int:
    """Read the scene's top-level `seed`."""
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise ParameterError(f'{source}: seed must be a whole number >= 0, got {value!r}')
    return value


def check_rate(spec: SensorSpec, time_step: float, source: str) -> None:
    """Refuse a sensor rate above the model's step rate (s), naming the field and the file."""
    step_rate = 1.0 / time_step
    if math.isfinite(spec.rate) and spec.rate > step_rate * (1.0 + 1e-9):
        raise ParameterError(
            f'{source}: sensors.rate {spec.rate:g} Hz is above the model step rate '
            f'{step_rate:g} Hz (time_step {time_step:g} s); a sensor samples at most '
            'once per step')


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
