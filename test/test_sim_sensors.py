"""The sensor chain against independent oracles (test/oracles.py): noise, delay, hold, encoder."""
from dataclasses import replace
import math

from flexbeam_sim.model.params import ParameterError
from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.model.sensors import Noise
from flexbeam_sim.model.sensors import SensorSpec
from flexbeam_sim.sim.sensors import Sensors
import numpy as np
from oracles import encoder_reading
from oracles import sample_variance_bounds
import pytest

THESIS = load_scene('scenes/thesis.yaml')
DT = 1e-3


def _measure(spec, steps, seed=0, rate=0.3, dt=DT):
    """Truth and measurement series of the thesis arm turning at `rate` then stopping."""
    plant = Plant(THESIS, 20, dt)
    sensors = Sensors(spec, dt, seed)
    sensors.restart(plant, 0, 0.0)
    truth, measured = [], []
    for n in range(1, steps + 1):
        plant.step_velocity(rate if n < steps // 2 else 0.0)
        sensors.observe(plant, n, n * dt)
        m = sensors.measure(n)
        truth.append((plant.hub_angle, plant.hub_rate, plant.tip_deflection))
        measured.append((m.hub_angle, m.hub_rate, m.tip_deflection))
    return np.array(truth), np.array(measured)


def test_ideal_sensors_deliver_the_truth():
    truth, measured = _measure(SensorSpec(), 500)
    assert np.array_equal(truth, measured)


def test_noise_has_the_seeded_variance_and_bias():
    sigma_rate, sigma_tip, bias = 0.01, 2e-4, 0.003
    spec = SensorSpec(hub_rate=Noise(sigma_rate, bias), tip_deflection=Noise(sigma_tip, -bias))
    steps = 6000
    truth, measured = _measure(spec, steps, seed=5)
    error = measured - truth
    for column, sigma, offset in ((1, sigma_rate, bias), (2, sigma_tip, -bias)):
        lo, hi = sample_variance_bounds(sigma, steps, 1e-6)
        centred = error[:, column] - offset
        assert lo < np.mean(centred ** 2) < hi
        assert abs(np.mean(centred)) < 5 * sigma / math.sqrt(steps)
    assert np.corrcoef(error[:, 1], error[:, 2])[0, 1] == pytest.approx(0.0, abs=0.06)
    assert np.array_equal(error[:, 0], np.zeros(steps))     # no noise asked on the angle


def test_one_seed_gives_one_series_and_another_seed_another():
    spec = SensorSpec(hub_rate=Noise(0.01), tip_deflection=Noise(1e-4))
    _, first = _measure(spec, 800, seed=9)
    _, again = _measure(spec, 800, seed=9)
    _, other = _measure(spec, 800, seed=10)
    assert np.array_equal(first, again)
    assert not np.allclose(first, other)


@pytest.mark.parametrize('k', [1, 3, 17])
def test_a_delay_of_k_steps_shifts_the_series_by_exactly_k_steps(k):
    noisy = SensorSpec(hub_rate=Noise(0.01, 0.001), tip_deflection=Noise(1e-4),
                       counts_per_revolution=2048)
    _, prompt = _measure(noisy, 1000, seed=4)
    _, late = _measure(replace(noisy, delay_steps=k), 1000, seed=4)
    assert np.array_equal(late[k:], prompt[:-k])
    assert np.all(late[:k] == late[0])        # before the first sample arrives: the initial one


def test_sample_and_hold_holds_each_sample_until_the_next():
    rate_hz = 40.0                              # every 25 steps of 1 ms
    truth, measured = _measure(SensorSpec(rate=rate_hz), 1000)
    steps = np.arange(1, 1001)
    taken = steps % 25 == 0
    assert np.array_equal(measured[taken], truth[taken])
    held = np.repeat(truth[taken], 25, axis=0)[: 1000 - 24]
    assert np.array_equal(measured[24:], held)
    assert len(np.unique(measured[:, 0])) <= 1 + taken.sum()


def test_hold_and_delay_compose():
    truth, measured = _measure(SensorSpec(rate=100.0, delay_steps=4), 600)
    steps = np.arange(1, 601)
    for n in (50, 123, 404, 599):
        source = ((n - 4) // 10) * 10           # the newest sample that has arrived
        assert np.array_equal(measured[n - 1], truth[source - 1])
    assert np.array_equal(measured[steps < 14], np.repeat(measured[:1], 13, axis=0))


def test_the_encoder_reports_whole_counts():
    truth, measured = _measure(SensorSpec(counts_per_revolution=1000), 1500)
    assert np.array_equal(measured[:, 0], encoder_reading(truth[:, 0], 1000))
    lag = truth[:, 0] - measured[:, 0]
    assert np.all((lag >= 0) & (lag < 2 * math.pi / 1000))


def test_a_sensor_rate_above_the_step_rate_is_refused_naming_the_field_and_the_file():
    with pytest.raises(ParameterError, match=r'scene\.yaml: sensors\.rate 2000 Hz is above'):
        Sensors(SensorSpec(rate=2000.0), 1e-3, 0, 'scene.yaml')
    Sensors(SensorSpec(rate=1000.0), 1e-3)      # once per step is allowed


def _engine(scene, dt=DT):
    from flexbeam_sim.sim.engine import Engine
    from flexbeam_sim.sim.engine import Limits
    engine = Engine(Plant(scene, 20, dt), Limits(10.0, 10.0))
    engine.command('velocity', 0.3)
    return engine


def test_the_engine_has_sensors_only_when_the_scene_asks():
    ideal = _engine(THESIS)
    assert ideal.sensors is None and 'step' not in vars(ideal)
    ideal.step()
    m = ideal.measurement()
    assert (m.hub_angle, m.hub_rate, m.tip_deflection) == (
        ideal.plant.hub_angle, ideal.plant.hub_rate, ideal.plant.tip_deflection)
    noisy = _engine(load_scene('scenes/noisy_sensors.yaml'))
    assert noisy.sensors is not None
    for _ in range(100):
        noisy.step()
    assert noisy.measurement().tip_deflection != noisy.plant.tip_deflection


def test_engine_measurement_is_the_same_in_two_runs_through_a_rebuild_and_a_reset():
    scene = load_scene('scenes/noisy_sensors.yaml')

    def run():
        engine = _engine(scene)
        series = []
        for n in range(900):
            if n == 300:
                engine.replace_plant(Plant(scene, 24, DT))
            if n == 600:
                engine.command('reset')
                engine.command('velocity', -0.2)
            engine.step()
            m = engine.measurement()
            series.append((m.hub_angle, m.hub_rate, m.tip_deflection))
        return np.array(series), engine
    first, engine = run()
    again, _ = run()
    assert np.array_equal(first, again)
    assert engine.sensors.samples > 900 * 50 * DT    # the noise stream ran on through both
    assert first[650, 1] < 0.0                       # after the reset, turning back


def test_a_plant_whose_step_is_slower_than_its_sensors_is_refused():
    scene = load_scene('scenes/noisy_sensors.yaml')
    with pytest.raises(ParameterError, match=r'noisy_sensors\.yaml: sensors\.rate 50 Hz'):
        Plant(scene, 20, 0.05)


def test_a_delayed_sensor_reads_its_initial_value_until_its_delay_has_passed():
    # docs/arm_effects.md: at start-up and after a reset, the reading of the state at that
    # instant (bias, quantization and noise included) until the first later sample arrives
    k = 7
    spec = SensorSpec(delay_steps=k, hub_rate=Noise(0.0, 0.01), counts_per_revolution=512)
    scene = replace(THESIS, sensors=spec)
    engine = _engine(scene)
    initial = engine.measurement()
    assert initial.hub_rate == 0.01 and initial.hub_angle == 0.0
    truth, read = [], []
    for _ in range(3 * k):
        truth.append((engine.plant.hub_angle, engine.plant.hub_rate))
        engine.step()
        read.append(engine.measurement())
    assert all(m == initial for m in read[:k - 1])
    assert read[k - 1] == initial and read[k].hub_rate == pytest.approx(truth[1][1] + 0.01)
    engine.command('reset')
    engine.command('velocity', -0.2)
    at_reset = engine.measurement()
    assert at_reset == initial            # the reset state, read at once
    for n in range(3 * k):
        engine.step()
        if n < k - 1:
            assert engine.measurement() == at_reset


def test_a_model_swap_keeps_what_a_delayed_sensor_has_in_flight():
    # the sensor does not see the model change: its delay line runs on through the swap
    k = 7
    scene = replace(THESIS, sensors=SensorSpec(delay_steps=k))

    def run(swap):
        engine = _engine(scene)
        series = []
        for n in range(60):
            if swap and n == 30:
                engine.replace_plant(Plant(scene, 20, DT))
            engine.step()
            series.append(engine.measurement().hub_angle)
        return np.array(series)
    assert np.array_equal(run(True), run(False))
