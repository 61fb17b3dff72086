"""The 3-D filter's block evaluations (model.propagate_rows, model.imu_rows) equal the one-state
forms exactly, and the vectorised NEES errors equal the per-sample formulas."""

from __future__ import annotations

import numpy as np
import pytest

from parachute_ros.core.estimation3d.config import Config3D, filter_model
from parachute_ros.core.estimation3d.estimator import Estimator3D
from parachute_ros.core.estimation3d.metrics import NEES_DOF, nees_errors
from parachute_ros.core.estimation3d.model import (
    N_WORK,
    freeze_apparent_mass,
    imu_dynamic,
    imu_rows,
    propagate,
    propagate_rows,
)
from parachute_ros.core.estimation3d.run import run_compiled
from parachute_ros.core.estimation3d.state import IH, IV, IW, IWUP, N_E, N_X, quat_to_grp
from parachute_ros.core.estimation3d.synthetic import DropSpec, _rot, drop3d
from parachute_ros.core.estimation3d.ukf import sigma_states
from parachute_ros.core.model.kernel import VARIABLE
from parachute_ros.core.model.system import load_system
from parachute_ros.core.sensors.models import load_sensor_profile


@pytest.fixture(scope="module")
def posterior():  # type: ignore[no-untyped-def]
    system = load_system("default")
    d = drop3d(system, load_sensor_profile("consumer"), DropSpec(spin_dps=360.0, coning_deg=15.0, duration_s=1.0),
               rate_hz=400.0, seed=4)
    est = Estimator3D(system)
    r = run_compiled(est, d.imu.stamps_s, d.imu.accel, d.imu.gyro, d.imu.accel_variance, d.imu.gyro_variance,
                     d.baro.stamps_s, d.baro.pressure_pa, d.baro.variance_pa2)
    X, E = np.empty((2 * N_E + 1, N_X)), np.empty((2 * N_E + 1, N_E))
    sigma_states(r.x[-1], r.P[-1], est.ut.lam, X, E)
    return system, r.x[-1].copy(), X


@pytest.mark.parametrize("freeze", [True, False])
@pytest.mark.parametrize("integrator", ["rk4", "heun"])
@pytest.mark.parametrize("dt", [0.0025, 0.025])  # one substep; three (max_step_s 0.011)
def test_block_evaluations_equal_the_one_state_forms_exactly(posterior, freeze: bool, integrator: str,  # type: ignore[no-untyped-def]
                                                             dt: float) -> None:
    system, x, X = posterior
    m = filter_model(system, Config3D(integrator=integrator, freeze_apparent_mass=freeze))
    assert freeze_apparent_mass(m, x) == 0
    assert (m.k.d.prm[VARIABLE] == 0.0) == freeze  # held coefficients, or the apparent-mass loop
    work, c = np.empty(N_WORK), np.empty((3, 3))
    lo, hi = 3, X.shape[0] - 2
    Xb = X.copy()
    assert propagate_rows(m, Xb, lo, hi, dt, work, c) == 0
    np.testing.assert_array_equal(Xb[:lo], X[:lo])  # rows outside the block untouched
    np.testing.assert_array_equal(Xb[hi:], X[hi:])
    for i in range(lo, hi):
        xi = X[i].copy()
        assert propagate(m, xi, dt, work, c) == 0
        np.testing.assert_array_equal(Xb[i], xi)
        assert np.max(np.abs(xi[:15] - X[i, :15])) > 1e-4  # the states moved
    Z = np.full((X.shape[0], 6), np.nan)
    assert imu_rows(m, Xb, Z, lo, hi, work, c) == 0
    assert np.all(np.isnan(Z[:lo])) and np.all(np.isnan(Z[hi:]))
    z = np.empty(6)
    for i in range(lo, hi):
        assert imu_dynamic(m, Xb[i], z, work, c) == 0
        np.testing.assert_array_equal(Z[i], z)


def _nees_errors_per_sample(x: np.ndarray, P: np.ndarray, tr: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """The definition, one sample at a time."""
    k = x.shape[0]
    e, cov = np.empty((k, NEES_DOF)), np.empty((k, NEES_DOF, NEES_DOF))
    names = [(IW, "p"), (IW + 1, "q"), (IW + 2, "r"), (IV, "u_r"), (IV + 1, "v_r"), (IV + 2, "w_r"),
             (IH, "altitude"), (IWUP, "wind_up")]
    for i in range(k):
        a, b = x[i, 0:4], np.array([tr["q0"][i], tr["q1"][i], tr["q2"][i], tr["q3"][i]])
        dq = np.array([a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3],
                       a[0] * b[1] - a[1] * b[0] - a[2] * b[3] + a[3] * b[2],
                       a[0] * b[2] + a[1] * b[3] - a[2] * b[0] - a[3] * b[1],
                       a[0] * b[3] - a[1] * b[2] + a[2] * b[1] - a[3] * b[0]])
        g = np.empty(3)
        quat_to_grp(dq, g)
        v = _rot(a[None])[0, 2, :]
        b1 = np.cross(v, [1.0, 0.0, 0.0] if abs(v[0]) < 0.9 else [0.0, 1.0, 0.0])
        b1 /= np.linalg.norm(b1)
        b2 = np.cross(v, b1)
        T = np.zeros((NEES_DOF, N_E))
        T[0, 0:3], T[1, 0:3] = b1, b2
        e[i, 0], e[i, 1] = -b1 @ g, -b2 @ g
        for j, (ix, name) in enumerate(names):
            e[i, 2 + j] = x[i, ix] - tr[name][i]
            T[2 + j, ix - 1] = 1.0
        cov[i] = T @ P[i] @ T.T
    return e, cov


def test_vectorised_nees_errors_equal_the_per_sample_definition() -> None:
    rng = np.random.default_rng(5)
    k = 200
    x = rng.normal(size=(k, N_X))
    q = rng.normal(size=(k, 4))
    q[:20] = [0.1, 0.95, 0.1, 0.0]  # symmetry axis near body x: the other reference axis
    x[:, 0:4] = q / np.linalg.norm(q, axis=1)[:, None]
    qt = x[:, 0:4] + 0.02 * rng.normal(size=(k, 4))
    qt /= np.linalg.norm(qt, axis=1)[:, None]
    qt[::3] *= -1.0  # the same rotations with the other quaternion sign
    A = rng.normal(size=(k, N_E, N_E))
    P = A @ A.transpose(0, 2, 1)
    tr = {f"q{i}": qt[:, i] for i in range(4)}
    for name in ("p", "q", "r", "u_r", "v_r", "w_r", "altitude", "wind_up"):
        tr[name] = rng.normal(size=k)
    e, cov = nees_errors(x, P, tr)
    e_ref, cov_ref = _nees_errors_per_sample(x, P, tr)
    np.testing.assert_allclose(e, e_ref, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(cov, cov_ref, rtol=1e-12, atol=1e-12)
    assert np.max(np.abs(e[:, 0:2])) > 1e-3  # attitude errors of a few 0.01 rad were seen
    same = dict(tr, **{f"q{i}": x[:, i] for i in range(4)})
    np.testing.assert_allclose(nees_errors(x, P, same)[0][:, 0:2], 0.0, atol=1e-15)
