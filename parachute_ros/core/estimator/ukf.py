"""Unscented filter steps on filterpy's machinery, the fast (vectorised) backend and P repair.

Both backends (this one and :mod:`.reference`) perform, in exact arithmetic, the same operations:

* predict: sigma points of (x, P) by :class:`filterpy.kalman.MerweScaledSigmaPoints`, each
  propagated by fx, then :func:`filterpy.kalman.unscented_transform` with Q;
* update: fresh sigma points of (x, P), hx at each, unscented transform with R, cross covariance
  Pxz = sum_i Wc_i (X_i - x)(Z_i - z)^T, S^-1 = inv(S), K = Pxz S^-1, x += K y,
  P -= K S K^T (filterpy's ``UnscentedKalmanFilter.update``).

The fast backend evaluates fx and hx once on the whole ``(2n+1, n)`` array of sigma points.
:func:`condition` keeps P symmetric positive definite (the estimator calls it after every step).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from filterpy.kalman import MerweScaledSigmaPoints, unscented_transform
from numpy.typing import NDArray

from .sensors import Measurement

Array = NDArray[np.float64]
Fx = Callable[[Array, float], Array]  # states (..., n), dt -> states
Hx = Callable[[Array, Measurement], Array]  # states (..., n), measurement -> (..., m)


# Merwe sigma-point set: alpha 1 with kappa 0 keeps every weight positive; beta 2 is optimal for
# Gaussian priors
ALPHA, BETA, KAPPA = 1.0, 2.0, 0.0


def sigma_points(n: int, alpha: float = ALPHA, beta: float = BETA,
                 kappa: float = KAPPA) -> MerweScaledSigmaPoints:
    return MerweScaledSigmaPoints(n, alpha=alpha, beta=beta, kappa=kappa)


@dataclass
class Pending:
    """A computed innovation waiting for the gate's decision."""

    meas: Measurement
    y: Array
    S: Array
    SI: Array
    Pxz: Array | None  # fast backend only
    nis: float


class Backend(Protocol):
    x: Array
    P: Array

    def predict(self, dt: float, Q: Array) -> None: ...

    def innovate(self, meas: Measurement) -> Pending: ...

    def commit(self, pending: Pending) -> None: ...


class FastUKF:
    """All sigma points through fx and hx as one array."""

    def __init__(self, n: int, fx: Fx, hx: Hx, *, alpha: float = ALPHA, beta: float = BETA,
                 kappa: float = KAPPA) -> None:
        self.points = sigma_points(n, alpha, beta, kappa)
        self.fx = fx
        self.hx = hx
        self.x = np.zeros(n)
        self.P = np.eye(n)
        self._sigmas = np.zeros((2 * n + 1, n))

    def predict(self, dt: float, Q: Array) -> None:
        sigmas = self.points.sigma_points(self.x, self.P)
        sigmas_f = self.fx(sigmas, dt)
        self.x, self.P = unscented_transform(sigmas_f, self.points.Wm, self.points.Wc, Q)

    def innovate(self, meas: Measurement) -> Pending:
        sig = self.points.sigma_points(self.x, self.P)
        self._sigmas = sig
        zs = np.atleast_2d(self.hx(sig, meas))
        wc = self.points.Wc
        zp, S = unscented_transform(zs, self.points.Wm, wc, meas.R)
        SI = np.linalg.inv(S)
        Pxz = ((sig - self.x) * wc[:, None]).T @ (zs - zp)
        y = meas.z - zp
        return Pending(meas, y, S, SI, Pxz, float(y @ SI @ y))

    def commit(self, pending: Pending) -> None:
        assert pending.Pxz is not None
        K = pending.Pxz @ pending.SI
        self.x = self.x + K @ pending.y
        self.P = self.P - K @ (pending.S @ K.T)


def condition(P: Array, *, floor: float = 1e-12) -> tuple[Array, bool]:
    """Symmetrised P; if its Cholesky factorisation fails, eigenvalues clipped at a floor.

    Returns (P, repaired). The floor is ``floor`` times the largest eigenvalue (at least
    ``floor`` itself), enough for the factorisation of the sigma-point spread to succeed.
    """
    Ps = 0.5 * (P + P.T)
    try:
        np.linalg.cholesky(Ps)
        return Ps, False
    except np.linalg.LinAlgError:
        pass
    w, v = np.linalg.eigh(Ps)
    lo = max(floor, floor * float(np.max(np.abs(w))))
    Pr = (v * np.maximum(w, lo)) @ v.T
    return 0.5 * (Pr + Pr.T), True
