"""Fisher information of the innovations, standard errors, correlations, identifiability.

With the pseudo-residuals e_k = |whitened innovation k| (:mod:`.likelihood`) and their
sensitivities J = de/dtheta (finite differences, optimiser coordinates theta: ln of the positive
parameters), F = J' W J (W: 2 for an accelerometer pair, 1 otherwise) is the Fisher information
sum dnu' S^-1 dnu. The covariance of theta is s^2 F^-1, s^2 = max(1, sum NIS / sum dim): the
observed innovation scale (a model error that inflates the NIS inflates the covariance with it),
or the sandwich F^-1 B F^-1 with B the block sums of the scores (:func:`block_scores`) when that
is larger: model error makes the innovations correlated over seconds, and the per-sample F
alone then claims far too small errors (measured: tau to 0.4 ms when it is off by 7 ms). The
consider terms (:func:`.fit.consider_shifts`: the shift of the estimate by one std of each IMU
scale-factor error, a per-drop draw no innovation reveals) are added to it.

Identifiability: F is normalised to unit diagonal (a correlation-like matrix) and
eigen-decomposed. Its rank counts eigenvalues above ``RANK_TOLERANCE`` times the largest; a
parameter is *not identifiable* when its information is nil (F_ii below ``RANK_TOLERANCE``
times the largest diagonal), when it lies in a direction of the spectrum below the rank
tolerance, or when its standard error exceeds ``MAX_RELATIVE_STD`` of its value (``MAX_STD`` in
its unit for tau and z_c, which may be 0). The covariance of the identifiable ones is computed
with the others held at their values (the block of F over the identifiable parameters).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.identification.parameters import PARAMETERS

Array = NDArray[np.float64]
RANK_TOLERANCE = 1e-9
# a parameter counts as identified when the bag determines it to better than these (a weak
# information that a noise-level motion carries is not an identification: measured on a 10 s
# drop without oscillation, dCN/dalpha 19 % and tau 0.06 s; with a 2 deg oscillation 0.3 % and
# 0.4 ms)
MAX_RELATIVE_STD = 0.1
MAX_STD = {"tau": 0.025, "z_c": 0.1}  # s, m


@dataclass
class FisherResult:
    names: tuple[str, ...]
    information: Array  # F in optimiser coordinates
    scale: float  # s^2
    covariance: Array  # (p, p) in optimiser coordinates, identifiable block; NaN elsewhere
    identifiable: dict[str, bool]
    reasons: dict[str, str]  # why a parameter is not identifiable
    rank: int
    condition_number: float  # of the normalised F (inf if singular)
    std: dict[str, float]  # physical units, NaN if not identifiable
    correlation: Array  # (p, p), NaN where not identifiable

    def physical_covariance(self, values: Mapping[str, float]) -> Array:
        """Covariance of the physical values (linearised: d value = value d ln value)."""
        g = np.array([values[n] if PARAMETERS[n].log else 1.0 for n in self.names])
        return np.asarray(self.covariance * np.outer(g, g))


def information(jac: Array, weights: Array) -> Array:
    return np.asarray(jac.T @ (jac * weights[:, None]))


def block_scores(jac: Array, e: Array, times: Array, block_s: float) -> Array:
    """B = sum over time blocks of (sum_k e_k J_k)(sum_k e_k J_k)': the outer product of the
    score (the gradient of sum e^2 / 2, exact for the norm pseudo-residuals) summed per block of
    ``block_s`` seconds; equals F in expectation for white innovations and a correct model, and
    carries the correlation of the innovations within a block otherwise."""
    g = jac * e[:, None]
    ids = np.floor(times / block_s).astype(np.int64)
    _, inv = np.unique(ids, return_inverse=True)
    sums = np.zeros((int(inv.max()) + 1 if inv.size else 0, jac.shape[1]))
    np.add.at(sums, inv, g)
    return np.asarray(sums.T @ sums)


def analyze_information(names: Sequence[str], F: Array, values: Mapping[str, float], *,
                        scale: float = 1.0, scores: Array | None = None,
                        consider: Sequence[Array] = ()) -> FisherResult:
    names = tuple(names)
    p = len(names)
    diag = np.diag(F).copy()
    reasons: dict[str, str] = {}
    dmax = float(np.max(diag)) if p else 0.0
    for i, n in enumerate(names):
        if not (diag[i] > RANK_TOLERANCE * dmax and diag[i] > 0.0):
            reasons[n] = "no information (the data do not depend on it)"
    d = np.sqrt(np.where(diag > 0.0, diag, 1.0))
    Fn = F / np.outer(d, d)
    w, v = np.linalg.eigh(Fn)
    wmax = float(np.max(w)) if p else 0.0
    small = w <= RANK_TOLERANCE * wmax
    rank = int(np.count_nonzero(~small))
    cond = math.inf if np.any(w <= 0.0) else float(wmax / np.min(w))
    for j in np.flatnonzero(small):
        for i, n in enumerate(names):
            if v[i, j] ** 2 > 0.1 and n not in reasons:
                reasons[n] = (f"in a direction of the Fisher information with eigenvalue "
                              f"{w[j] / wmax:.2g} of the largest (rank {rank} of {p})")
    cov = np.full((p, p), np.nan)
    for _ in range(p):  # drop unidentifiable ones until the rest are well determined
        keep = [i for i, n in enumerate(names) if n not in reasons]
        if not keep:
            break
        fi = np.linalg.inv(F[np.ix_(keep, keep)])
        sub = np.asarray(scale * fi)
        if scores is not None:  # sandwich F^-1 B F^-1 where it is the larger
            robust = fi @ scores[np.ix_(keep, keep)] @ fi
            if np.trace(robust / np.outer(np.sqrt(np.diag(sub)), np.sqrt(np.diag(sub)))) > len(keep):
                sub = np.asarray(robust)
        for d in consider:  # shifts by one std of an unmodelled error, with the others held
            dk = np.asarray(d)[keep]
            sub = sub + np.outer(dk, dk)
        worst = None
        for a, i in enumerate(keep):
            n = names[i]
            sd = math.sqrt(max(sub[a, a], 0.0))
            limit = MAX_STD.get(n)
            if limit is None:
                bad = sd > MAX_RELATIVE_STD if PARAMETERS[n].log else False
                txt = f"relative standard error {sd:.2g} > {MAX_RELATIVE_STD:g}"
            else:
                bad, txt = sd > limit, f"standard error {sd:.3g} {PARAMETERS[n].unit} > {limit:g}"
            if bad and (worst is None or sd > worst[1]):
                worst = (n, sd, txt)
        if worst is None:
            cov[np.ix_(keep, keep)] = sub
            break
        reasons[worst[0]] = worst[2]
    ident = {n: n not in reasons for n in names}
    std = {}
    for i, n in enumerate(names):
        s = math.sqrt(cov[i, i]) if ident[n] else math.nan
        std[n] = s * values[n] if PARAMETERS[n].log else s
    sdiag = np.sqrt(np.diag(cov))
    corr = cov / np.outer(sdiag, sdiag)
    return FisherResult(names, F, scale, cov, ident, reasons, rank, cond, std, corr)
