"""
The scene's `sensors` section: what the measured topics see, as a scene gives it.

The section (SI units; every part optional, all off by default):

    seed: 7                          # top level: the noise's seed (default 0)
    sensors:
      rate: 250.0                    # Hz, sample-and-hold (absent: every model step)
      delay_steps: 2                 # transport delay, model steps (absent: 0)
      hub_angle: {counts_per_revolution: 4096}     # encoder quantization
      hub_rate: {noise: 0.005, bias: 0.001}        # rad/s: standard deviation, offset
      tip_deflection: {noise: 2.0e-5, bias: 0.0}   # m (a strain gauge)

A spec beside the hub's friction (hub.py) and the actuator (actuator.py);
sampling it at run time is sim/sensors.py's.
"""
from __future__ import annotations

from dataclasses import dataclass
import math

from flexbeam_sim.model.params import ParameterError
from flexbeam_sim.model.params import read_section

FIELDS = ('rate', 'delay_steps', 'hub_angle', 'hub_rate', 'tip_deflection')
NOISY = ('hub_rate', 'tip_deflection')
# Samples older than the delay are dropped, so the history the sensors keep
# (their horizon) is the delay itself; this bounds it to what a recording of
# the outputs could still show as a delay rather than as a different run.
MAX_DELAY_STEPS = 100_000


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
    read_section(section, FIELDS, 'sensors', source)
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
        read_section(encoder, ('counts_per_revolution',), 'sensors.hub_angle', source,
                     'a mapping with counts_per_revolution')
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
    read_section(section, ('noise', 'bias'), prefix, source, 'a mapping with noise and bias')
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
