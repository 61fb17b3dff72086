"""The filter's sigma-point set, the backend interface and the repair of P.

The backends (:mod:`.compiled`, the filter, and the test oracle :mod:`.reference`) perform, in
exact arithmetic, the same operations:

* predict: sigma points of (x, P) by :class:`filterpy.kalman.MerweScaledSigmaPoints`, each
  propagated by fx, then :func:`filterpy.kalman.unscented_transform` with Q;
* update: fresh sigma points of (x, P), hx at each, unscented transform with R, cross covariance
  Pxz = sum_i Wc_i (X_i - x)(Z_i - z)^T, S^-1 = inv(S), K = Pxz S^-1, x += K y,
  P -= K S K^T (filterpy's ``UnscentedKalmanFilter.update``).

:func:`condition` keeps P symmetric positive definite (the estimator calls it after every step).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from filterpy.kalman import MerweScaledSigmaPoints
from numpy.typing import NDArray

from parachute_ros.core.estimation.sensors import Measurement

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
    Pxz: Array | None  # compiled backend only
    nis: float


class Backend(Protocol):
    x: Array
    P: Array

    def predict(self, dt: float, Q: Array) -> None: ...

    def innovate(self, meas: Measurement) -> Pending: ...

    def commit(self, pending: Pending) -> None: ...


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
