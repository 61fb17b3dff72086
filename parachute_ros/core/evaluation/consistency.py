"""Filter consistency against truth: NEES, conditioning on per-run draws, fraction in band.

For a consistent filter the NEES (x_hat - x)^T P^-1 (x_hat - x) of a k-dimensional state is
chi-square distributed with k degrees of freedom (the two-sided bands:
:func:`~parachute_ros.core.estimation.consistency.chi2_band`).

A *consider* parameter c (one constant draw per run, carried in P but never estimated, such as
the gyro scale factor) breaks that within one run: its error is the same at every sample, so a
run with a small draw is cautious and one with a large draw overconfident, while the ensemble of
runs is consistent. :func:`conditional_on_draws` removes the draws: the Gaussian conditioning of
the estimate on the true c (Schmidt-Kalman; Bar-Shalom, Li & Kirubarajan, "Estimation with
Applications to Tracking and Navigation", 2001, sec. 1.4.12 for the conditional Gaussian), after
which the NEES of a consistent filter is chi-square again whatever the draw.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.estimation.consistency import chi2_band

Array = NDArray[np.float64]


def nees(errors: Array, covariances: Array) -> Array:
    """NEES per sample: errors (N, k), covariances (N, k, k) -> (N,)."""
    e = np.asarray(errors, dtype=float)
    c = np.asarray(covariances, dtype=float)
    sol = np.linalg.solve(c, e[..., None])[..., 0]
    out: Array = np.einsum("ni,ni->n", e, sol)
    return out


def conditional_on_draws(errors: Array, covariances: Array, cross: Array, draw_covariances: Array,
                         draw_errors: Array) -> tuple[Array, Array]:
    """Errors and covariances of k states conditioned on the true values of m other states.

    ``errors`` (N, k) = x_hat - x; ``covariances`` (N, k, k) = P_xx; ``cross`` (N, k, m) = P_xc;
    ``draw_covariances`` (N, m, m) = P_cc (positive definite); ``draw_errors`` (N, m) or (m,)
    dc = c_true - c_hat. The conditional mean of x given c_true is x_hat + P_xc P_cc^-1 dc, so
    the conditional error is e + P_xc P_cc^-1 dc and its covariance P_xx - P_xc P_cc^-1 P_cx.
    Meant for per-run constants (a consider state, an unobservable offset). Raises ValueError
    on mismatched shapes or a P_cc that is not positive definite.
    """
    e = np.asarray(errors, dtype=float)
    c = np.asarray(covariances, dtype=float)
    pxc = np.asarray(cross, dtype=float)
    pcc = np.asarray(draw_covariances, dtype=float)
    n, k = e.shape if e.ndim == 2 else (-1, -1)
    m = pxc.shape[-1] if pxc.ndim == 3 else -1
    if (n < 0 or m < 1 or c.shape != (n, k, k) or pxc.shape != (n, k, m)
            or pcc.shape != (n, m, m)):
        raise ValueError(f"conditional_on_draws: shapes errors {e.shape}, covariances {c.shape}, "
                         f"cross {pxc.shape}, draw_covariances {pcc.shape} do not match (N, k), "
                         f"(N, k, k), (N, k, m), (N, m, m)")
    dc = np.broadcast_to(np.asarray(draw_errors, dtype=float), (n, m))
    try:
        np.linalg.cholesky(pcc)
    except np.linalg.LinAlgError as err:
        raise ValueError("conditional_on_draws: draw_covariances must be positive definite") from err
    gain = np.linalg.solve(pcc, np.transpose(pxc, (0, 2, 1)))  # (N, m, k) = P_cc^-1 P_cx
    e_c: Array = e + np.einsum("nmk,nm->nk", gain, dc)
    c_c: Array = c - np.einsum("nkm,nmj->nkj", pxc, gain)
    return e_c, c_c


def fraction_in_band(values: Array, dof: int, probability: float = 0.95) -> float:
    """Fraction of ``values`` inside the two-sided chi-square band (NaN for no values)."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return float("nan")
    lo, hi = chi2_band(dof, probability)
    return float(np.mean((v >= lo) & (v <= hi)))
