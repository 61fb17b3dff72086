"""The plain reference path of the 3-D filter: filterpy's sigma-point machinery.

Sigma points from ``MerweScaledSigmaPoints`` (SciPy's upper Cholesky factor: its rows are the
columns of the lower one) on the error coordinates, the means and covariances from
``unscented_transform``; every sigma point is propagated and evaluated (no shared dynamic
parts). The process and measurement functions are those of :mod:`.model` (one state per call),
so the two paths differ only in the unscented algebra (tests: same estimates to 1e-6).
"""

from __future__ import annotations

import numpy as np
from filterpy.kalman import MerweScaledSigmaPoints, unscented_transform
from numpy.typing import NDArray

from parachute_ros.core.estimation3d.model import (
    N_WORK,
    FilterModel,
    baro_pressure,
    decay_baro_offset,
    freeze_apparent_mass,
    imu_add_bias,
    imu_dynamic,
    propagate,
)
from parachute_ros.core.estimation3d.state import IQ, N_E, N_X, from_error, to_error
from parachute_ros.core.estimation3d.ukf import condition

Array = NDArray[np.float64]


class ReferenceUKF:
    def __init__(self, model: FilterModel, *, alpha: float, beta: float, kappa: float, floor: float) -> None:
        self.model = model
        self.floor = floor
        self.points = MerweScaledSigmaPoints(N_E, alpha=alpha, beta=beta, kappa=kappa)

    def _sigmas(self, x: Array, P: Array) -> tuple[Array, Array, Array]:
        q_hat = x[IQ:IQ + 4].copy()
        e0 = np.empty(N_E)
        to_error(x, q_hat, e0)
        E = self.points.sigma_points(e0, P)
        X = np.empty((E.shape[0], N_X))
        for i in range(E.shape[0]):
            from_error(E[i], q_hat, X[i])
        return E, X, q_hat

    def _update(self, x: Array, P: Array, E: Array, em: Array, q_ref: Array, Z: Array, z: Array, R: Array,
                gate: float) -> tuple[float, bool]:
        zm, S = unscented_transform(Z, self.points.Wm, self.points.Wc, R)
        Pxz = np.einsum("i,ij,ik->jk", self.points.Wc, E - em, Z - zm)
        y = z - zm
        Si = np.linalg.inv(S)
        nis = float(y @ Si @ y)
        ok = bool(np.isfinite(nis)) and not (gate > 0.0 and nis > gate)
        e = em.copy()
        if ok:
            K = Pxz @ Si
            e = e + K @ y
            P -= K @ S @ K.T
        condition(P, self.floor)
        from_error(e, q_ref, x)
        return nis, ok

    def imu_step(self, x: Array, P: Array, Q: Array, dt: float, z: Array, R: Array,
                 gate: float) -> tuple[int, float, bool]:
        status = freeze_apparent_mass(self.model, x)
        _, X, _ = self._sigmas(x, P)
        work, c = np.empty(N_WORK), np.empty((3, 3))
        for i in range(X.shape[0]):
            s = propagate(self.model, X[i], dt, work, c)
            status = status or s
            decay_baro_offset(self.model, X[i], dt)
        q_ref = X[0, IQ:IQ + 4].copy()
        E = np.empty((X.shape[0], N_E))
        for i in range(X.shape[0]):
            to_error(X[i], q_ref, E[i])
        em, Pp = unscented_transform(E, self.points.Wm, self.points.Wc, Q)
        P[:, :] = Pp
        Z = np.empty((X.shape[0], 6))
        for i in range(X.shape[0]):
            s = imu_dynamic(self.model, X[i], Z[i], work, c)
            status = status or s
            imu_add_bias(X[i], Z[i])
        nis, ok = self._update(x, P, E, em, q_ref, Z, z, R, gate)
        return status, nis, ok

    def baro_step(self, x: Array, P: Array, dt: float, pressure: float, var: float,
                  gate: float) -> tuple[float, bool]:
        E, X, q_hat = self._sigmas(x, P)
        em = self.points.Wm @ E
        c = np.empty((3, 3))
        Z = np.array([[baro_pressure(self.model, X[i], dt, c)] for i in range(X.shape[0])])
        return self._update(x, P, E, em, q_hat, Z, np.array([pressure]), np.array([[var]]), gate)
