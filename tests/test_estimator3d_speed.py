"""What the 3-D filter's speed work must not change: the integrator rule (auto), the covariance
block the offline run keeps, the one-pass bag reader, the chi-square quantiles without scipy.stats."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.stats import chi2

from parachute_ros.bag.reader import read_baro_arrays, read_imu_arrays, read_imu_baro_truth, read_truth
from parachute_ros.bag.synthetic import DropBagOptions, make_drop_bag
from parachute_ros.core.estimation.consistency import chi2_band, chi2_gate
from parachute_ros.core.estimation3d.config import HEUN_MAX_STEP_S, Config3D, filter_model
from parachute_ros.core.estimation3d.estimator import Estimator3D
from parachute_ros.core.estimation3d.model import N_WORK, freeze_apparent_mass, propagate
from parachute_ros.core.estimation3d.offline import Inputs3D, estimate
from parachute_ros.core.estimation3d.run import run_compiled
from parachute_ros.core.estimation3d.state import IV, IW, N_E, N_OUT_E, N_X
from parachute_ros.core.model.system import load_system
from parachute_ros.core.sensors.models import load_sensor_profile


@pytest.fixture(scope="module")
def system():  # type: ignore[no-untyped-def]
    return load_system("default")


@pytest.fixture(scope="module")
def bag400(system, tmp_path_factory):  # type: ignore[no-untyped-def]
    path = tmp_path_factory.mktemp("bag400") / "bag"
    return make_drop_bag(system, load_sensor_profile("consumer"), path,
                         DropBagOptions(duration_s=0.6, imu_rate_hz=400.0, baro_rate_hz=50.0, seed=4,
                                        spin_rate_dps=360.0, coning_deg=15.0)).path


def _inputs(path: Path) -> Inputs3D:
    imu, baro = read_imu_arrays(path), read_baro_arrays(path)
    return Inputs3D(imu.t, imu.accel, imu.gyro, imu.accel_cov[:, 0], imu.gyro_cov[:, 0], baro.t, baro.pressure_pa,
                    baro.variance_pa2)


def _state() -> np.ndarray:
    x = np.zeros(N_X)
    x[0:4] = np.array([0.97, 0.12, -0.2, 0.05]) / np.linalg.norm([0.97, 0.12, -0.2, 0.05])
    x[IW:IW + 3] = [0.4, -0.3, 6.3]  # rad/s: a 360 deg/s spin with coning rates
    x[IV:IV + 3] = [1.5, -0.8, 24.0]  # m/s
    x[10] = 1200.0  # m
    return x


def test_auto_integrates_with_heun_up_to_its_substep_and_rk4_beyond(system) -> None:  # type: ignore[no-untyped-def]
    models = {name: filter_model(system, Config3D(integrator=name)) for name in ("auto", "heun", "rk4")}
    work, c = np.empty(N_WORK), np.empty((3, 3))
    # 2.5 ms and 5 ms: one Heun substep each; 10 ms: one RK4 substep; 11.5 ms: two RK4 substeps of 5.75 ms
    for dt, same_as in ((0.0025, "heun"), (0.005, "heun"), (0.010, "rk4"), (0.0115, "rk4")):
        out = {}
        for name, m in models.items():
            y = _state()
            freeze_apparent_mass(m, y)
            assert propagate(m, y, dt, work, c) == 0
            out[name] = y
        np.testing.assert_array_equal(out["auto"], out[same_as])
        assert np.max(np.abs(out["heun"] - out["rk4"])) > 0.0  # the two integrators do differ
    assert 0.005 < HEUN_MAX_STEP_S < 0.011 / 2.0 + 1e-12


def test_reference_path_follows_the_auto_rule_at_400_hz(system, bag400) -> None:  # type: ignore[no-untyped-def]
    inputs = _inputs(bag400)
    _, _, fast = estimate(system, inputs, cov_block=N_E)
    _, _, ref = estimate(system, inputs, reference=True, cov_block=N_E)
    _, _, heun = estimate(system, inputs, cfg=Config3D(integrator="heun"), cov_block=N_E)
    assert fast.t.size == ref.t.size > 200
    np.testing.assert_allclose(ref.x, fast.x, rtol=0.0, atol=1e-6)
    np.testing.assert_allclose(ref.P, fast.P, rtol=0.0, atol=1e-6)
    np.testing.assert_array_equal(fast.x, heun.x)  # 2.5 ms intervals: auto is Heun


def test_the_offline_run_keeps_the_leading_covariance_block(system, bag400) -> None:  # type: ignore[no-untyped-def]
    s = _inputs(bag400)
    args = (s.t_imu, s.accel, s.gyro, s.accel_var, s.gyro_var, s.t_baro, s.pressure, s.baro_var)
    full = run_compiled(Estimator3D(system), *args)
    part = run_compiled(Estimator3D(system), *args, cov_block=N_OUT_E)
    assert full.P.shape[1:] == (N_E, N_E) and part.P.shape[1:] == (N_OUT_E, N_OUT_E)
    np.testing.assert_array_equal(part.x, full.x)
    np.testing.assert_array_equal(part.P, full.P[:, :N_OUT_E, :N_OUT_E])
    with pytest.raises(ValueError, match=r"cov_block: expected 1\.\.21, got 0"):
        run_compiled(Estimator3D(system), *args, cov_block=0)
    with pytest.raises(ValueError, match=r"cov_block must be in 11\.\.21"):
        estimate(system, s, cov_block=3)


def test_one_pass_reader_returns_what_the_three_readers_do(bag400) -> None:  # type: ignore[no-untyped-def]
    imu, baro, truth = read_imu_baro_truth(bag400)
    imu1, baro1, truth1 = read_imu_arrays(bag400), read_baro_arrays(bag400), read_truth(bag400)
    assert truth is not None and truth1 is not None and set(truth) == set(truth1)
    for k, v in truth1.items():
        np.testing.assert_array_equal(truth[k], v)
    for a, b in ((imu, imu1), (baro, baro1)):
        for name, v in vars(b).items():
            if isinstance(v, np.ndarray):
                np.testing.assert_array_equal(getattr(a, name), v)
            else:
                assert getattr(a, name) == v
    with pytest.raises(Exception, match=r"no topic '/nope'"):
        read_imu_baro_truth(bag400, imu_topic="/nope")


def test_chi_square_quantiles_are_scipy_stats_values() -> None:
    a = 0.5 * (1.0 - 0.95)  # the band's tail probability as chi2_band computes it
    for dof in (1, 6, 10, 60, 120):
        lo, hi = chi2_band(dof)
        assert (lo, hi) == (float(chi2.ppf(a, dof)), float(chi2.ppf(1.0 - a, dof)))
        assert chi2_gate(dof, 0.999) == float(chi2.ppf(0.999, dof))
