"""The gyro scale factor as a consider (Schmidt) state (``model.consider_gyro_scale``).

A consider state is carried in the covariance but never updated: after any number of
accelerometer, gyro and barometer updates its estimate is still 0 and its std still the data
sheet's tolerance, while the other states see its correlation. All three backends share the
update (the full update with the consider entries restored), so they still agree.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from estimator_data import make_drop

from parachute_ros.core.estimator import DescentEstimator, EstimatorConfig
from parachute_ros.core.estimator.sensors import imu_measurements
from parachute_ros.core.measurements import ImuSample

CFG = EstimatorConfig.defaults().with_updates({"model.consider_gyro_scale": True})


def _run(backend: str) -> DescentEstimator:
    drop = make_drop("hemispherical", duration_s=1.0, seed=4)
    est = DescentEstimator(drop.filter_system, CFG.with_updates({"backend": backend}))
    for s in drop.samples:
        est.process_imu(s) if isinstance(s, ImuSample) else est.process_baro(s)
    return est


def test_consider_state_keeps_its_value_and_variance_through_every_update() -> None:
    est = _run("compiled")
    i = est.layout.index("gyro_scale")
    assert est.health()["resets"] == 0 and est.health()["sensors"]["gyro"]["accepted"] > 90
    assert abs(float(est.x[i])) < 1e-12
    assert math.sqrt(float(est.P[i, i])) == pytest.approx(CFG.number("gyro.scale_error_std"),
                                                          rel=1e-5)



def test_consider_state_replaces_the_per_sample_scale_variance() -> None:
    drop = make_drop("hemispherical", duration_s=1.0, seed=4)
    est = DescentEstimator(drop.filter_system, CFG)
    s = next(x for x in drop.samples if isinstance(x, ImuSample) and abs(x.gyro[1]) > 0.1)
    gyro = imu_measurements(s, est.frames, CFG)[1]
    plain = imu_measurements(s, est.frames, CFG.with_updates({"model.consider_gyro_scale": False}))[1]
    assert gyro.R[0, 0] == pytest.approx(s.gyro_cov[4])  # type: ignore[index]
    assert plain.R[0, 0] == pytest.approx(s.gyro_cov[4] + (  # type: ignore[index]
        CFG.number("gyro.scale_error_std") * float(plain.z[0])) ** 2)


@pytest.mark.slow
def test_backends_agree_with_the_consider_state() -> None:
    xs = {b: _run(b).x for b in ("compiled", "fast", "reference")}
    assert np.allclose(xs["compiled"], xs["reference"], rtol=1e-9, atol=1e-6)
    assert np.allclose(xs["fast"], xs["reference"], rtol=1e-9, atol=1e-6)
