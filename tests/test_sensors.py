"""Sensor error models and profiles (parachute_ros.core.sensors.models)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from parachute_ros.core.errors import ConfigError
from parachute_ros.core.sensors.models import (
    AxisErrors,
    BaroProfile,
    ImuProfile,
    lagged,
    load_sensor_profile,
    orientation_with_noise,
    sample_variance,
    simulate_baro,
    simulate_imu,
    white_noise_std,
)

RATE = 400.0


def _imu(accel: AxisErrors | None = None, gyro: AxisErrors | None = None, jitter: float = 0.0) -> ImuProfile:
    zero = AxisErrors(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    return ImuProfile(name="t", datasheet="-", rate_hz=RATE, rate_jitter_s=jitter, accel=accel or zero,
                      gyro=gyro or zero, has_orientation=False, orientation_noise_rad=0.0)


def _baro(**kw: float) -> BaroProfile:
    base = dict(rate_hz=50.0, rate_jitter_s=0.0, noise_pa=0.0, offset_pa=0.0, offset_sigma_pa=0.0, lag_s=0.0,
                quantization_pa=0.0)
    base.update(kw)
    return BaroProfile(name="b", datasheet="-", **base)


def _grid(n: int) -> np.ndarray:
    return np.arange(n) / RATE


@pytest.mark.parametrize("name", ["consumer", "tactical"])
def test_shipped_profiles_cite_datasheets_and_have_errors(name: str) -> None:
    p = load_sensor_profile(name)
    assert any(k in p.imu.datasheet for k in ("DS-000347", "ADIS16465"))
    assert "MS5611" in p.baro.datasheet
    for axis in (p.imu.accel, p.imu.gyro):
        assert axis.noise_density > 0 and axis.bias_random_walk > 0 and axis.range > 0
    assert p.baro.noise_pa > 0 and p.baro.lag_s > 0


def test_tactical_imu_is_quieter_than_consumer() -> None:
    c, t = load_sensor_profile("consumer").imu, load_sensor_profile("tactical").imu
    assert t.gyro.noise_density < c.gyro.noise_density
    assert t.gyro.bias_random_walk < c.gyro.bias_random_walk / 10
    assert t.accel.noise_density < c.accel.noise_density


def test_datasheet_unit_conversions() -> None:
    c = load_sensor_profile("consumer").imu
    assert c.accel.noise_density == pytest.approx(70e-6 * 9.80665, rel=1e-3)  # 70 ug/sqrt(Hz)
    assert c.gyro.noise_density == pytest.approx(math.radians(2.8e-3), rel=1e-3)  # 2.8 mdps/sqrt(Hz)
    assert c.gyro.quantization == pytest.approx(math.radians(1 / 65.5), rel=1e-3)
    t = load_sensor_profile("tactical").imu
    assert t.gyro.noise_density == pytest.approx(math.radians(0.15 / 60.0), rel=1e-3)  # 0.15 deg/sqrt(h)


def test_white_noise_std_matches_the_density() -> None:
    nd = 1e-3
    meas = simulate_imu(_grid(200_000), np.zeros((200_000, 3)), np.zeros((200_000, 3)),
                        _imu(accel=AxisErrors(nd, 0, 0, 0, 0, 0)), rate_hz=RATE, seed=1)
    sigma = white_noise_std(nd, RATE)
    assert sigma == pytest.approx(nd * math.sqrt(200.0))
    assert np.std(meas.accel, axis=0) == pytest.approx([sigma] * 3, rel=0.01)
    assert np.all(np.abs(meas.accel.mean(axis=0)) < 4 * sigma / math.sqrt(200_000))
    assert np.all(meas.gyro == 0.0)
    assert meas.accel_variance == pytest.approx(sigma**2)


def test_bias_random_walk_increments() -> None:
    k = 2e-4
    meas = simulate_imu(_grid(100_000), np.zeros((100_000, 3)), np.zeros((100_000, 3)),
                        _imu(gyro=AxisErrors(0, 0, k, 0, 0, 0)), rate_hz=RATE, seed=2)
    steps = np.diff(meas.gyro, axis=0)
    assert np.std(steps, axis=0) == pytest.approx([k * math.sqrt(1 / RATE)] * 3, rel=0.02)
    np.testing.assert_array_equal(meas.gyro, meas.gyro_bias)


def test_scale_factor_and_turn_on_bias_are_drawn_per_run() -> None:
    x = np.tile([1.0, -2.0, 4.0], (100, 1))
    scales, biases = [], []
    for seed in range(400):
        m = simulate_imu(_grid(100), x, x, _imu(accel=AxisErrors(0, 0.05, 0, 0.01, 0, 0)), rate_hz=RATE, seed=seed)
        resid = m.accel - m.accel_bias
        np.testing.assert_allclose(resid / x, np.tile(1 + m.accel_scale, (100, 1)), rtol=1e-12)
        scales.append(m.accel_scale)
        biases.append(m.accel_bias[0])
    assert np.std(scales) == pytest.approx(0.01, rel=0.1)
    assert np.std(biases) == pytest.approx(0.05, rel=0.1)


def test_quantization_and_range() -> None:
    q, r = 0.01, 0.5
    x = np.column_stack([np.linspace(-1, 1, 1000)] * 3)
    m = simulate_imu(_grid(1000), x, x, _imu(accel=AxisErrors(0, 0, 0, 0, q, r)), rate_hz=RATE, seed=0)
    np.testing.assert_allclose(m.accel / q, np.round(m.accel / q), atol=1e-9)
    assert m.accel.max() == pytest.approx(r) and m.accel.min() == pytest.approx(-r)
    inside = np.abs(x[:, 0]) < r - q
    assert np.max(np.abs(m.accel[inside, 0] - x[inside, 0])) <= q / 2 + 1e-12
    assert sample_variance(AxisErrors(0, 0, 0, 0, q, 0), RATE) == pytest.approx(q**2 / 12)


def test_same_seed_same_draws_independent_of_length() -> None:
    prof = load_sensor_profile("consumer").imu
    a = simulate_imu(_grid(1000), np.zeros((1000, 3)), np.zeros((1000, 3)), prof, rate_hz=RATE, seed=5)
    b = simulate_imu(_grid(4000), np.zeros((4000, 3)), np.zeros((4000, 3)), prof, rate_hz=RATE, seed=5)
    c = simulate_imu(_grid(1000), np.zeros((1000, 3)), np.zeros((1000, 3)), prof, rate_hz=RATE, seed=6)
    np.testing.assert_array_equal(a.accel_scale, b.accel_scale)
    np.testing.assert_array_equal(a.gyro_bias[0], b.gyro_bias[0])
    assert not np.array_equal(a.accel, c.accel)


def test_time_stamp_jitter_is_bounded_and_monotonic() -> None:
    t = _grid(50_000)
    m = simulate_imu(t, np.zeros((t.size, 3)), np.zeros((t.size, 3)), _imu(jitter=1e-4), rate_hz=RATE, seed=3)
    assert np.std(m.stamps_s - t) == pytest.approx(1e-4, rel=0.05)
    assert np.max(np.abs(m.stamps_s - t)) <= 0.4 / RATE + 1e-15
    assert np.all(np.diff(m.stamps_s) > 0)


def test_baro_lag_reaches_63_percent_after_one_time_constant() -> None:
    t = np.arange(0, 2.0, 1e-4)
    step = np.where(t >= 0.5, 1000.0, 0.0)
    y = lagged(t, step, 0.05)
    i = np.searchsorted(t, 0.55)
    assert (y[i] - 0.0) / 1000.0 == pytest.approx(1 - math.exp(-1), abs=0.01)
    assert y[0] == 0.0 and y[-1] == pytest.approx(1000.0)


def test_baro_offset_noise_and_quantization() -> None:
    t = np.arange(0, 100.0, 1 / 400)
    p_true = np.full(t.size, 90000.0)
    tb = np.arange(0, 100.0, 1 / 50)
    m = simulate_baro(t, p_true, tb, _baro(noise_pa=2.0, offset_pa=10.0, offset_sigma_pa=5.0, quantization_pa=1.0),
                      seed=4)
    assert m.pressure_pa.size == tb.size
    assert np.all(m.pressure_pa == np.round(m.pressure_pa))
    assert np.mean(m.pressure_pa) - 90000.0 == pytest.approx(m.offset_pa, abs=4 * 2.0 / math.sqrt(tb.size) + 0.5)
    assert np.std(m.pressure_pa) == pytest.approx(math.sqrt(4.0 + 1 / 12), rel=0.05)
    assert m.variance_pa2 == pytest.approx(4.0 + 1 / 12)


def test_orientation_noise_angle() -> None:
    q = np.tile([0.0, 0.0, 0.0, 1.0], (20000, 1))
    noisy = orientation_with_noise(q, 0.01, seed=1)
    np.testing.assert_allclose(np.linalg.norm(noisy, axis=1), 1.0, atol=1e-12)
    angle = 2 * np.arccos(np.clip(noisy[:, 3], -1, 1))
    assert np.sqrt(np.mean(angle**2)) == pytest.approx(0.01 * math.sqrt(3), rel=0.03)


def test_ideal_profile_has_no_errors() -> None:
    p = load_sensor_profile("ideal")
    for axis in (p.imu.accel, p.imu.gyro):
        assert axis == AxisErrors(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert p.baro.noise_pa == p.baro.lag_s == p.baro.offset_sigma_pa == 0.0


def test_profile_errors_name_the_field() -> None:
    with pytest.raises(ConfigError, match=r"imu\.accel: unknown key 'noise'"):
        load_sensor_profile({"imu": {"accel": {"noise": 1}}, "baro": {}})
    with pytest.raises(ConfigError, match=r"baro\.noise_pa: must be >= 0, got -1"):
        load_sensor_profile({"imu": {}, "baro": {"noise_pa": -1}})
    with pytest.raises(ConfigError, match=r"is a device file \(kind: imu\), not a sensor profile"):
        load_sensor_profile("icm42688p")
    with pytest.raises(ConfigError, match="no file 'nosuch' and no preset"):
        load_sensor_profile("nosuch")
