"""The plain filterpy reference path: one ``UnscentedKalmanFilter`` with per-sigma-point fx/hx.

This is the textbook use of filterpy (``predict(dt, fx=...)``, ``update(z, R, hx=...)``), kept so
that any faster implementation can be checked against it (``backend: reference`` in the
keyword of DescentEstimator, a test oracle; the tests require both paths to agree to 1e-6). The only additions:

* the sigma points of the update are drawn afresh from the current (x, P) (filterpy would reuse
  those drawn at the end of ``predict``, which are stale after a first update of the same step;
  after a predict they are identical up to the symmetrisation done between the steps);
* the innovation and its NIS are computed first with filterpy's ``unscented_transform`` so that
  the estimator can gate it before ``update`` is called.
"""

from __future__ import annotations

import contextlib

import numpy as np
from filterpy.kalman import UnscentedKalmanFilter, unscented_transform

from parachute_ros.core.estimation.sensors import Measurement
from parachute_ros.core.estimation.ukf import ALPHA, BETA, KAPPA, Array, Fx, Hx, Pending, sigma_points


class ReferenceUKF:
    def __init__(self, n: int, fx: Fx, hx: Hx, *, alpha: float = ALPHA, beta: float = BETA,
                 kappa: float = KAPPA) -> None:
        self.points = sigma_points(n, alpha, beta, kappa)
        self._fx = fx
        self._hx = hx
        self.ukf = UnscentedKalmanFilter(dim_x=n, dim_z=1, dt=0.01, hx=self._unused_hx,
                                         fx=self._unused_fx, points=self.points)

    @staticmethod
    def _unused_fx(x: Array, dt: float) -> Array:
        raise RuntimeError("fx is passed per call")

    @staticmethod
    def _unused_hx(x: Array) -> Array:
        raise RuntimeError("hx is passed per call")

    @property
    def x(self) -> Array:
        return np.asarray(self.ukf.x, dtype=float)

    @x.setter
    def x(self, value: Array) -> None:
        self.ukf.x = np.array(value, dtype=float)

    @property
    def P(self) -> Array:
        return np.asarray(self.ukf.P, dtype=float)

    @P.setter
    def P(self, value: Array) -> None:
        self.ukf.P = np.array(value, dtype=float)

    def predict(self, dt: float, Q: Array) -> None:
        fx = self._fx

        def fx_point(x: Array, dt: float) -> Array:
            return fx(x, dt)

        self.ukf.Q = Q
        # If only the redraw of the sigma points at the end of filterpy's predict fails, x and P
        # already are the predicted ones; the estimator repairs P next.
        with contextlib.suppress(np.linalg.LinAlgError):
            self.ukf.predict(dt=dt, fx=fx_point)

    def innovate(self, meas: Measurement) -> Pending:
        sig = self.points.sigma_points(self.ukf.x, self.ukf.P)
        self.ukf.sigmas_f = sig
        zs = np.atleast_2d([self._hx(s, meas) for s in sig])
        zp, S = unscented_transform(zs, self.points.Wm, self.points.Wc, meas.R)
        SI = np.linalg.inv(S)
        y = meas.z - zp
        return Pending(meas, y, S, SI, None, float(y @ SI @ y))

    def commit(self, pending: Pending) -> None:
        meas, hx = pending.meas, self._hx

        def hx_point(x: Array) -> Array:
            return np.atleast_1d(hx(x, meas))

        self.ukf.update(meas.z, R=meas.R, hx=hx_point)
