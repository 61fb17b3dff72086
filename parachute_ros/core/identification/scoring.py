"""Bounded Fisher scoring: the minimiser of the prediction-error fit (:func:`.fit.fit`).

The criterion J = sum e^2 / 2 of the pseudo-residuals e = sqrt(NIS) (:mod:`.likelihood`) is
minimised by Levenberg-Marquardt steps on the Fisher information F = J' W J (:func:`.fisher.information`,
W = 2 for an accelerometer pair), not on the Gauss-Newton matrix J' J of the norms: near the
minimum J' J carries half the accelerometer's curvature (the norm of a 2-D whitened innovation
only sees its component along the innovation), so its steps overshoot along the accelerometer's
directions, and a trust region (:func:`scipy.optimize.least_squares`, measured on a 40 s
cruciform drop with tau = 0.2 s) then crawls along the curved, weakly determined valley (a
common scale of dCN/dalpha, k11 and k33) by 2-5 in J per iteration and stops 9 % short in
dCN/dalpha after 15 iterations.

* Jacobian: central differences of step ``step`` in the optimiser coordinates, the one-sided
  three-point formula within ``step`` of a bound (both of second order; a forward difference
  carries half the step times the curvature, which on this far-from-quadratic J displaces the
  point where its gradient vanishes along that valley by several sigmas).
* Step: (F + mu diag F) d = -J' e over the coordinates not held at a bound by the gradient;
  the point is clipped to the bounds; mu is divided by 3 after a decrease, multiplied by 4
  until one.
* Converged when the predicted decrease of the full scoring step, g' F^-1 g / 2, is below
  ``tolerance`` (0.005: the minimum lies within 0.1 standard deviation in the metric of F), or
  no step decreases J, or after ``max_iterations`` Jacobians; the Jacobian returned is the one
  at the returned point.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.identification.pool import SERIAL, Workers

Array = NDArray[np.float64]
#: residual function: coordinates -> (pseudo-residuals, Fisher weight of each)
Residuals = Callable[[Array], tuple[Array, Array]]
#: multiples of an accepted step tried after it while J keeps decreasing
EXTRAPOLATION = (2.0, 4.0, 8.0)


@dataclass
class ScoringResult:
    x: Array  # coordinates at the minimum
    fun: Array  # pseudo-residuals there
    jac: Array  # their Jacobian there
    weights: Array
    status: str  # "converged", "no decrease", "iterations"
    iterations: int  # Jacobians computed
    evaluations: int  # residual evaluations, Jacobians included
    #: per Jacobian: (J there, predicted decrease of the full scoring step g' F^-1 g / 2, mu)
    history: list[tuple[float, float, float]] = field(default_factory=list)


def difference_points(x: Array, lo: Array, hi: Array, step: float) -> tuple[list[Array], list[float]]:
    """The 2 points per coordinate of :func:`jacobian` at ``x`` and per coordinate the side of
    the one-sided formula (+1, -1; 0: central)."""
    points, signs = [], []
    for i in range(x.size):
        d = np.zeros(x.size)
        d[i] = step
        if x[i] - step >= lo[i] and x[i] + step <= hi[i]:
            points += [x + d, x - d]
            signs.append(0.0)
        else:
            s = 1.0 if x[i] + 2.0 * step <= hi[i] else -1.0  # away from the bound it sits at
            points += [x + s * d, x + 2.0 * s * d]
            signs.append(s)
    return points, signs


def difference_jacobian(r: list[Array], e: Array, signs: list[float], step: float) -> Array:
    """The Jacobian from the residuals ``r`` at :func:`difference_points` (``e``: at x)."""
    cols = []
    for i, s in enumerate(signs):
        a, b = r[2 * i], r[2 * i + 1]
        if s == 0.0:
            cols.append((a - b) / (2.0 * step))
        else:
            cols.append(s * (-3.0 * e + 4.0 * a - b) / (2.0 * step))
    return np.column_stack(cols)


def jacobian(fun: Residuals, x: Array, e: Array, lo: Array, hi: Array, step: float, *,
             workers: Workers = SERIAL) -> tuple[Array, int]:
    """Central differences of ``fun`` at ``x`` (residuals ``e`` there; the one-sided
    three-point formula within ``step`` of a bound); returns (Jacobian, evaluations). The
    2 evaluations per coordinate run on ``workers``."""
    points, signs = difference_points(x, lo, hi, step)
    r = [er for er, _ in workers.map(fun, points)]
    return difference_jacobian(r, e, signs, step), len(points)


def minimize(fun: Residuals, x0: Array, lo: Array, hi: Array, *, step: float = 1e-3,
             max_iterations: int = 20, tolerance: float = 0.005,
             workers: Workers = SERIAL) -> ScoringResult:
    """Bounded Fisher scoring from ``x0`` (module docstring). With more than one of ``workers``
    the Jacobian's evaluations run concurrently, and each trial step is evaluated together
    with the first extrapolations after it (the same points the serial search would try,
    some of them in vain): the decisions, hence the result, are those of the serial run."""
    x = np.clip(np.asarray(x0, dtype=float), lo, hi)
    e, w = fun(x)
    cost = 0.5 * float(e @ e)
    evaluations, iterations, mu, status = 1, 0, 1e-3, "iterations"
    history: list[tuple[float, float, float]] = []
    jac = np.zeros((e.size, x.size))
    ahead = workers.workers - 1  # extrapolations evaluated along with a trial step
    while iterations < max_iterations:
        jac, n = jacobian(fun, x, e, lo, hi, step, workers=workers)
        evaluations += n
        iterations += 1
        g = jac.T @ e
        F = jac.T @ (jac * w[:, None])
        held = ((x <= lo) & (g > 0.0)) | ((x >= hi) & (g < 0.0))
        free = np.flatnonzero(~held & (np.diag(F) > 0.0))
        if free.size == 0:
            status = "converged"
            break
        Ff, gf = F[np.ix_(free, free)], g[free]
        predicted = 0.5 * float(gf @ np.linalg.lstsq(Ff, gf, rcond=None)[0])
        history.append((cost, predicted, mu))
        if predicted < tolerance:
            status = "converged"
            break
        for _ in range(12):
            d = np.zeros(x.size)
            d[free] = -np.linalg.solve(Ff + mu * np.diag(np.diag(Ff)), gf)
            xb = x
            trials = [np.clip(xb + d, lo, hi)] + [np.clip(xb + t * d, lo, hi) for t in EXTRAPOLATION[:ahead]]
            done = workers.map(fun, trials)
            evaluations += len(trials)
            en, wn = done[0]
            cn = 0.5 * float(en @ en)
            if cn < cost:
                x, e, w, cost = trials[0], en, wn, cn
                mu = max(mu / 3.0, 1e-7)
                # F overstates the curvature along the valley: go on while J decreases
                extra = list(zip(trials[1:], done[1:], strict=True))
                for k in range(len(EXTRAPOLATION)):
                    if not extra:
                        more = [np.clip(xb + t * d, lo, hi) for t in EXTRAPOLATION[k:k + workers.workers]]
                        extra = list(zip(more, workers.map(fun, more), strict=True))
                        evaluations += len(more)
                    xt, (et, wt) = extra.pop(0)
                    ct = 0.5 * float(et @ et)
                    if ct >= cost:
                        break
                    x, e, w, cost = xt, et, wt, ct
                break
            mu *= 4.0
        else:
            status = "no decrease"
            break
    if status == "iterations":  # the last step moved the point: the Jacobian at the returned point
        jac, n = jacobian(fun, x, e, lo, hi, step, workers=workers)
        evaluations += n
    return ScoringResult(x=x, fun=e, jac=jac, weights=w, status=status, iterations=iterations,
                         evaluations=evaluations, history=history)
