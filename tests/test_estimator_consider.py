"""The gyro scale factor as a consider (Schmidt) state (``model.consider_gyro_scale``).

A consider state is carried in the covariance but never updated: after any number of
accelerometer, gyro and barometer updates its estimate is still 0 and its std still the data
sheet's tolerance, while the other states see its correlation. All three backends share the
update (the full update with the consider entries restored), so they still agree. And the NEES
conditioned on the drawn value of a consider parameter (``consistency.conditional_on_draws``)
is chi-square whatever the draw, where the plain NEES of one run is not.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from estimator_data import make_drop

from parachute_ros.core.estimation import DescentEstimator, EstimatorConfig
from parachute_ros.core.estimation.sensors import imu_measurements
from parachute_ros.core.evaluation.consistency import conditional_on_draws, fraction_in_band, nees
from parachute_ros.core.sensors.samples import ImuSample

CFG = EstimatorConfig.defaults().with_updates({"model.consider_gyro_scale": True})


def _run(backend: str) -> DescentEstimator:
    drop = make_drop("hemispherical", duration_s=1.0, seed=4)
    est = DescentEstimator(drop.filter_system, CFG, backend=backend)
    for s in drop.samples:
        est.process_imu(s) if isinstance(s, ImuSample) else est.process_baro(s)
    return est


def test_consider_state_keeps_its_value_and_variance_through_every_update() -> None:
    est = _run("compiled")
    i = est.layout.index("gyro_scale")
    assert est.health()["resets"] == 0 and est.health()["sensors"]["gyro"]["accepted"] > 90
    assert abs(float(est.x[i])) < 1e-12
    assert math.sqrt(float(est.P[i, i])) == pytest.approx(CFG.gyro.scale_error_std,
                                                          rel=1e-5)



def test_consider_state_replaces_the_per_sample_scale_variance() -> None:
    drop = make_drop("hemispherical", duration_s=1.0, seed=4)
    est = DescentEstimator(drop.filter_system, CFG)
    s = next(x for x in drop.samples if isinstance(x, ImuSample) and abs(x.gyro[1]) > 0.1)
    gyro = imu_measurements(s, est.frames, CFG)[1]
    plain = imu_measurements(s, est.frames, CFG.with_updates({"model.consider_gyro_scale": False}))[1]
    assert gyro.R[0, 0] == pytest.approx(s.gyro_cov[4])  # type: ignore[index]
    assert plain.R[0, 0] == pytest.approx(s.gyro_cov[4] + (  # type: ignore[index]
        CFG.gyro.scale_error_std * float(plain.z[0])) ** 2)


@pytest.mark.slow
def test_backends_agree_with_the_consider_state() -> None:
    xs = {b: _run(b).x for b in ("compiled", "reference")}
    assert np.allclose(xs["compiled"], xs["reference"], rtol=1e-9, atol=1e-6)


def _gaussian_runs(draw_sigmas: float, *, k: int = 3, n: int = 4000, seed: int = 7
                   ) -> tuple[np.ndarray, ...]:
    """A linear-Gaussian 'filter' with a consider parameter c ~ N(0, 1): x = a c + noise, the
    estimate 0, P = a a^T + Pn, P_xc = a. One run = one fixed draw c = ``draw_sigmas``."""
    rng = np.random.default_rng(seed)
    a = np.array([1.5, -0.7, 0.4])[:k]
    pn = np.diag([0.3, 0.5, 0.2])[:k, :k]
    x = draw_sigmas * a + rng.multivariate_normal(np.zeros(k), pn, n)
    P = np.broadcast_to(np.outer(a, a) + pn, (n, k, k)).copy()
    return -x, P, np.broadcast_to(a[:, None], (n, k, 1)).copy(), np.ones((n, 1, 1))  # e = -x


@pytest.mark.parametrize("draw", [0.05, 3.0])
def test_conditioning_on_the_drawn_consider_parameter_restores_the_chi_square_nees(draw: float) -> None:
    e, P, pxc, pcc = _gaussian_runs(draw)
    plain = nees(e, P)
    e_c, P_c = conditional_on_draws(e, P, pxc, pcc, [draw])  # c_true - c_hat = draw
    cond = nees(e_c, P_c)
    # one run with a small draw is cautious, with a large one overconfident (mean NEES != 3)
    assert (plain.mean() < 2.3) if draw < 1.0 else (plain.mean() > 8.0)
    assert abs(cond.mean() - 3.0) < 0.15  # chi-square, 3 dof: mean 3 (std of the mean 0.04)
    assert abs(fraction_in_band(cond, 3) - 0.95) < 0.015


def test_conditioning_on_two_draws_equals_conditioning_on_them_one_after_the_other() -> None:
    rng = np.random.default_rng(3)
    a = rng.normal(size=(6, 6))
    full = a @ a.T + 6.0 * np.eye(6)  # joint covariance of 4 states and 2 draws
    e = rng.normal(size=(5, 6))  # errors of all six, five samples
    dc = -e[:, 4:]  # c_true - c_hat = -(c_hat - c_true)
    P = np.broadcast_to(full, (5, 6, 6))
    both = conditional_on_draws(e[:, :4], P[:, :4, :4], P[:, :4, 4:], P[:, 4:, 4:], dc)
    e5, c5 = conditional_on_draws(e[:, :5], P[:, :5, :5], P[:, :5, 5:], P[:, 5:, 5:], dc[:, 1:])
    one_by_one = conditional_on_draws(e5[:, :4], c5[:, :4, :4], c5[:, :4, 4:], c5[:, 4:, 4:],
                                      -e5[:, 4:])
    assert np.allclose(both[0], one_by_one[0]) and np.allclose(both[1], one_by_one[1])


def test_conditional_on_draws_names_mismatched_shapes() -> None:
    e, P, pxc, pcc = _gaussian_runs(1.0)
    with pytest.raises(ValueError, match=r"cross \(4000, 2, 1\)"):
        conditional_on_draws(e, P, pxc[:, :2], pcc, [0.0])
    with pytest.raises(ValueError, match="positive definite"):
        conditional_on_draws(e, P, pxc, np.zeros((4000, 1, 1)), [0.0])
