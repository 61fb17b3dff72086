"""The barometer's Gauss-Markov port error in the 3-D filter: found in the pressure, modelled as
the barometer offset, better than a white-noise barometer on a drop with a coloured error."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from parachute_ros.bag.reader import read_baro_arrays, read_imu_arrays
from parachute_ros.bag.synthetic import DropBagOptions, make_drop_bag
from parachute_ros.cli.main import main
from parachute_ros.core.errors import ConfigError
from parachute_ros.core.estimation3d.config import Config3D, canopy_offset
from parachute_ros.core.estimation3d.estimator import Estimator3D
from parachute_ros.core.estimation3d.metrics import evaluate
from parachute_ros.core.estimation3d.offline import Inputs3D, estimate
from parachute_ros.core.estimation3d.port_error import port_error_from_data
from parachute_ros.core.estimation3d.run import run_compiled
from parachute_ros.core.estimation3d.state import IBP, N_E
from parachute_ros.core.estimation3d.synthetic import DropSpec, drop3d
from parachute_ros.core.evaluation.consistency import fraction_in_band
from parachute_ros.core.model.system import load_system
from parachute_ros.core.sensors.models import load_sensor_profile


def gauss_markov(t: np.ndarray, tau_s: float, std: float, seed: int) -> np.ndarray:
    """Exact discretisation of a first-order Gauss-Markov process on stamps ``t``, started stationary."""
    rng = np.random.default_rng(seed)
    b = np.empty(t.size)
    b[0] = std * rng.normal()
    for k in range(1, t.size):
        phi = math.exp(-(t[k] - t[k - 1]) / tau_s)
        b[k] = phi * b[k - 1] + std * math.sqrt(1.0 - phi * phi) * rng.normal()
    return b


def test_port_error_from_data_is_unbiased_over_seeds() -> None:
    """tau 0.5 s, sigma 40 Pa, white 3 Pa on a curved descent (300 Pa/s) over 40 s at 50 Hz:
    the mean over 20 seeds within 12 % (tau) and 5 % (sigma); one seed's spread is about 20 %
    and 10 %, so the means' standard errors are about 5 % and 2 %."""
    t = np.arange(0.0, 40.0, 0.02)
    taus, stds = [], []
    for seed in range(20):
        p = 9.0e4 + 300.0 * t + 0.5 * t**2 + gauss_markov(t, 0.5, 40.0, seed)
        p += np.random.default_rng(100 + seed).normal(0.0, 3.0, t.size)
        pe = port_error_from_data(t, p)
        assert pe is not None
        taus.append(pe.tau_s)
        stds.append(pe.std_pa)
    assert np.mean(taus) == pytest.approx(0.5, rel=0.12)
    assert np.mean(stds) == pytest.approx(40.0, rel=0.05)


def test_port_error_from_data_without_samples_or_correlation() -> None:
    t = np.arange(0.0, 0.5, 0.02)
    assert port_error_from_data(t, np.full(t.size, 9e4)) is None  # 25 samples
    t = np.arange(0.0, 20.0, 0.02)
    alternating = 9e4 + np.where(np.arange(t.size) % 2 == 0, 5.0, -5.0)
    assert port_error_from_data(t, alternating) is None  # C(1) < 0: nothing correlated


@pytest.fixture(scope="module")
def coloured_drop():  # type: ignore[no-untyped-def]
    """A 40 s spinning, coning drop (consumer IMU at 100 Hz, barometer 50 Hz) whose pressure has
    an injected port error: Gauss-Markov, tau 1 s, sigma 40 Pa."""
    system = load_system("default")
    d = drop3d(system, load_sensor_profile("consumer"), DropSpec(spin_dps=90.0, coning_deg=15.0, duration_s=40.0),
               rate_hz=100.0, seed=5)
    pressure = d.baro.pressure_pa + gauss_markov(d.baro.stamps_s, 1.0, 40.0, 11)
    return system, d, pressure


def _run(system, d, pressure, cfg, baro_var):  # type: ignore[no-untyped-def]
    est = Estimator3D(system, cfg)
    r = run_compiled(est, d.imu.stamps_s, d.imu.accel, d.imu.gyro, d.imu.accel_variance, d.imu.gyro_variance,
                     d.baro.stamps_s, pressure, baro_var)
    ev = evaluate(r.t, r.x, r.P, d.truth, canopy_offset(est.model), after_s=5.0)
    return r, ev["rms"]["descent_rate_mps"], fraction_in_band(r.nis["baro"], 1, 0.95)


def test_gauss_markov_offset_beats_a_white_noise_barometer_on_a_coloured_port_error(coloured_drop) -> None:  # type: ignore[no-untyped-def]
    system, d, pressure = coloured_drop
    sel = d.baro.stamps_s >= 5.0
    pe = port_error_from_data(d.baro.stamps_s[sel], pressure[sel])
    assert pe is not None
    assert 0.5 <= pe.tau_s <= 2.0  # one realisation of 35 correlation times (module test above: unbiased)
    assert pe.std_pa == pytest.approx(40.0, rel=0.25)
    var = d.baro.variance_pa2
    white, v_white, nis_white = _run(system, d, pressure, Config3D(), var)
    _, v_inflated, nis_inflated = _run(system, d, pressure, Config3D(), var + pe.std_pa**2)
    gm, v_gm, nis_gm = _run(system, d, pressure, Config3D(baro_bias_tau_s=pe.tau_s, baro_bias_std=pe.std_pa), var)
    assert white.counts.resets == gm.counts.resets == 0
    # the white-noise barometer follows the port error: metres per second off, NIS out of band
    assert v_white > 2.0 and nis_white < 0.5
    # inflating the white noise restores the NIS but the error, coloured, still moves the rate
    assert nis_inflated > 0.8
    assert v_gm < 0.5 * v_inflated and v_gm < 0.5
    assert nis_gm > 0.85


def test_the_reference_path_matches_with_a_gauss_markov_offset(tmp_path: Path) -> None:
    system = load_system("default")
    bag = make_drop_bag(system, load_sensor_profile("consumer"), tmp_path / "bag",
                        DropBagOptions(duration_s=1.5, imu_rate_hz=100.0, baro_rate_hz=50.0, seed=3,
                                       spin_rate_dps=360.0, coning_deg=15.0))
    imu, baro = read_imu_arrays(bag.path), read_baro_arrays(bag.path)
    inputs = Inputs3D(imu.t, imu.accel, imu.gyro, imu.accel_cov[:, 0], imu.gyro_cov[:, 0], baro.t,
                      baro.pressure_pa + 30.0, baro.variance_pa2)
    cfg = Config3D(baro_bias_tau_s=0.3, baro_bias_std=30.0)
    _, _, fast = estimate(system, inputs, cfg=cfg, cov_block=N_E)
    _, _, ref = estimate(system, inputs, cfg=cfg, reference=True, cov_block=N_E)
    _, _, walk = estimate(system, inputs)
    assert fast.t.size == ref.t.size > 100
    np.testing.assert_allclose(ref.x, fast.x, rtol=0.0, atol=1e-6)
    np.testing.assert_allclose(ref.P, fast.P, rtol=0.0, atol=1e-6)
    # the offset's variance stays near its stationary value (a random walk's would only grow or
    # be observed down) and the two models differ
    assert float(np.max(fast.P[:, IBP - 1, IBP - 1])) <= 1.2 * 30.0**2
    assert float(np.max(np.abs(fast.x[:, IBP] - walk.x[:, IBP]))) > 0.1


def test_bad_time_constant_names_the_field() -> None:
    with pytest.raises(ConfigError, match=r"baro_bias_tau_s.*-1"):
        Config3D(baro_bias_tau_s=-1.0).validate()


def test_firm_nose_cone_with_the_port_error_modelled(tmp_path: Path) -> None:
    """The nose cone's drogue (a section swinging under the drogue, 40 Pa of port error about a
    smooth descent): the barometer NIS in band, which a white-noise barometer leaves at 0.75
    (docs/estimator3d.md), is above 0.8 with the port error as the offset; the descent rate
    stays within 1 m/s of the barometric reference."""
    bag = Path(__file__).resolve().parents[1] / "bags" / "ncsu_firm" / "government_work_1_nosecone"
    assert main(["estimate3d", str(bag), "--system", "firm_subscale", "--out", str(tmp_path),
                 "--port-error", "phase"]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    drogue = summary["phases"]["drogue"]
    port = drogue["port_error_from_data"]
    assert 30.0 <= port["std_pa"] <= 60.0 and 0.2 <= port["tau_s"] <= 1.2
    assert drogue["filter_model_error"]["baro_bias_tau_s"] == port["tau_s"]
    assert drogue["filter_model_error"]["baro_bias_std"] == port["std_pa"]
    assert drogue["resets"] == 0
    assert drogue["nis_in_band_fraction"]["baro"] >= 0.8
    assert abs(drogue["median_error_mps"]) < 1.0
