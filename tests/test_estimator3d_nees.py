"""Consistency of the 3-D filter on synthetic spinning, coning drops with the model error of a
synthetic drop (config.SYNTHETIC_MODEL_ERROR): the Monte Carlo average NEES of a few seeds inside
its 95 % band; with the defaults, sized for real descents, below it; and the altitude error as the
drawn barometer offset (the one NEES component that is a per-run draw)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from parachute_ros.core.estimation.consistency import chi2_band
from parachute_ros.core.estimation3d.config import SYNTHETIC_MODEL_ERROR, Config3D, canopy_offset
from parachute_ros.core.estimation3d.estimator import Estimator3D
from parachute_ros.core.estimation3d.metrics import NEES_DOF, evaluate, monte_carlo_nees, truth_at
from parachute_ros.core.estimation3d.run import Run3D, run_compiled
from parachute_ros.core.estimation3d.state import IH
from parachute_ros.core.estimation3d.synthetic import Drop3D, DropSpec, drop3d
from parachute_ros.core.model import atmosphere
from parachute_ros.core.model.system import System, load_system
from parachute_ros.core.sensors.models import load_sensor_profile

SEEDS = (1, 2, 3, 4)
AFTER_S = 5.0


def _run(system: System, d: Drop3D, cfg: Config3D) -> tuple[Estimator3D, Run3D]:
    est = Estimator3D(system, cfg)
    r = run_compiled(est, d.imu.stamps_s, d.imu.accel, d.imu.gyro, d.imu.accel_variance, d.imu.gyro_variance,
                     d.baro.stamps_s, d.baro.pressure_pa, d.baro.variance_pa2)
    return est, r


@pytest.fixture(scope="module")
def runs() -> list[tuple[Drop3D, Estimator3D, Run3D]]:
    system = load_system("default")
    prof = load_sensor_profile("consumer")
    out = []
    for seed in SEEDS:
        d = drop3d(system, prof, DropSpec(spin_dps=90.0, coning_deg=15.0, wind_mps=5.0, turbulence_mps=1.0,
                                          duration_s=9.0), rate_hz=100.0, seed=seed)
        out.append((d, *_run(system, d, Config3D(**SYNTHETIC_MODEL_ERROR)),
                    _run(system, d, Config3D())[1]))
    return out


def test_monte_carlo_nees_with_the_synthetic_model_error_is_inside_its_band(runs) -> None:  # type: ignore[no-untyped-def]
    """The time mean of the average NEES over the seeds inside the 95 % band of chi2(10 M) / M
    (M = 4: 6.1-14.8; measured 9.3). With the defaults, sized for real descents (rate_psd 0.1,
    velocity_psd 0.1), it is 2.2: conservative, below the band."""
    ev = [evaluate(r.t, r.x, r.P, d.truth, canopy_offset(est.model), after_s=AFTER_S) for d, est, r, _ in runs]
    assert all(r.counts.resets == 0 for _, _, r, _ in runs)
    mc = monte_carlo_nees([e["nees"] for e in ev])
    lo, hi = chi2_band(NEES_DOF * len(SEEDS))
    assert mc["band_lo"] == pytest.approx(lo / len(SEEDS)) and mc["band_hi"] == pytest.approx(hi / len(SEEDS))
    assert mc["band_lo"] <= mc["mean"] <= mc["band_hi"], mc
    ev_d = [evaluate(r.t, r.x, r.P, d.truth, canopy_offset(est.model), after_s=AFTER_S) for d, est, _, r in runs]
    mc_d = monte_carlo_nees([e["nees"] for e in ev_d])
    assert mc_d["mean"] < mc["band_lo"], mc_d  # the real-descent defaults: conservative here
    for e in ev:  # the accuracy limits of issue 17 still hold on every seed
        assert e["rms"]["tilt_deg"] <= 1.5 and e["rms"]["total_alpha_deg"] <= 3.0
        assert e["rms"]["descent_rate_mps"] <= 0.3 and e["rms"]["horizontal_air_speed_mps"] <= 0.5


@pytest.mark.parametrize("seed", [7, 11])  # barometer offsets drawn +234 and +364 Pa (1.6 and 2.4 sigma)
def test_the_altitude_error_is_the_drawn_barometer_offset(seed: int) -> None:
    """A constant pressure offset and the altitude move the pressure alike: the altitude error is
    the run's drawn offset over dp/dh, up to what the model's density (0.1 % per 10 m) through the
    sink rate tells the filter, which its sigma shows (0.8-1 of that of ``baro_bias_std``; the
    estimate moves by at most 3 sqrt(sigma_0^2 - sigma^2) from the offset's). So the altitude's NEES
    component is about the run's own draw's (b / baro_bias_std)^2, one value per run, and over M
    runs the mean of M draws: seeds 1-4 0.04, 1-6 0.14, 1-12 0.90 (the 0.01-0.3 seen before)."""
    system = load_system("default")
    d = drop3d(system, load_sensor_profile("consumer"), DropSpec(spin_dps=90.0, coning_deg=15.0, duration_s=8.0),
               rate_hz=100.0, seed=seed)
    cfg = Config3D()
    _, r = _run(system, d, cfg)
    sel = r.t >= r.t[0] + AFTER_S
    err = r.x[sel, IH] - truth_at(d.truth, r.t[sel])["altitude"]
    dpdh = float(atmosphere.density_clamped(float(np.mean(r.x[sel, IH])))) * system.gravity_mps2
    sd0 = math.hypot(cfg.baro_bias_std / dpdh, 1.0)  # the initial altitude sigma (estimator.initialize)
    sd = np.sqrt(r.P[sel, IH - 1, IH - 1])
    assert abs(d.baro.offset_pa) > 1.5 * cfg.baro_bias_std
    assert np.all((sd > 0.8 * sd0) & (sd <= sd0))
    moved = 3.0 * math.sqrt(sd0**2 - float(sd[-1]) ** 2)
    assert abs(float(np.mean(err)) + d.baro.offset_pa / dpdh) < moved
    assert float(np.mean(err**2 / sd**2)) > 1.5  # this run's draw, not an inconsistency
