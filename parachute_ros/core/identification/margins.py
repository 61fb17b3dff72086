"""Stability margins of an identified system and their uncertainty.

Figures (from :func:`parachute_ros.core.stability.margins.analyze` of the identified system): the
largest real part of the pitch roots (1/s), damping ratio and period of the oscillatory pitch
mode, dCN/dalpha at the trim and its critical-value margin (dCN/dalpha - critical dCN/dalpha,
1/rad) and the Routh-Hurwitz margins. Their covariance is propagated from the parameter
covariance by linearisation (central differences in the optimiser coordinates) and checked by
sampling (parameters drawn from the Gaussian of the estimate; mean, std and the fraction of
stable draws): :func:`propagate`, shared with the live margins of the estimator's learned
constants (:mod:`parachute_ros.core.identification.learned`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.errors import ParachuteError
from parachute_ros.core.identification.parameters import (
    PARAMETERS,
    SystemBuilder,
    from_coordinates,
    system_with,
    to_coordinates,
)
from parachute_ros.core.model.system import System
from parachute_ros.core.stability.margins import StabilityResult, analyze

Array = NDArray[np.float64]


def figures(system: System, *, altitude_m: float, pade_order: int = 3) -> dict[str, float]:
    """Scalar margins of ``system`` at ``altitude_m`` (m MSL), NaN where undefined."""
    return result_figures(analyze(system, altitude_m=altitude_m, pade_order=pade_order))


def result_figures(r: StabilityResult) -> dict[str, float]:
    """Scalar margins of one analysis (NaN where undefined)."""
    nan = math.nan
    m = r.mode
    crit = r.critical_cn_alpha
    out = {"largest_real_part": float(np.max(r.eigenvalues.real)) if r.eigenvalues.size else nan,
           "damping_ratio": m.damping_ratio if m else nan, "period_s": m.period_s if m else nan,
           "cn_alpha": float(r.derived.CN_alpha),
           "cn_alpha_margin": r.derived.CN_alpha - crit if crit is not None else nan,
           "critical_cn_alpha": crit if crit is not None else nan,
           "stable": 1.0 if r.stable else 0.0}
    for k, v in r.routh.margins.items():
        out[f"routh_{k}"] = float(v)
    return out


def propagate(at: Callable[[Array], dict[str, float]], theta: Array, cov: Array, steps: Array, *,
              base: dict[str, float] | None = None, samples: int = 0, seed: int = 0,
              lower: Array | None = None) -> dict[str, Any]:
    """{figure: {value, std_linearized, mean_sampled, std_sampled, samples}} plus
    ``stable_fraction`` of the figures ``at(theta)`` for coordinates ~ N(theta, cov).

    Linearisation: central differences of ``at`` with the half steps ``steps`` (a failed
    evaluation, :class:`ParachuteError`, makes that gradient NaN), std = sqrt(g' cov g).
    Sampling: ``samples`` draws (clipped below at ``lower``; a failed evaluation is skipped).
    ``base``: ``at(theta)`` when the caller has it already."""
    n = len(theta)
    base = at(theta) if base is None else base
    grads: dict[str, Array] = {k: np.zeros(n) for k in base}
    for j in range(n):
        lo, hi = theta.copy(), theta.copy()
        lo[j] -= steps[j]
        hi[j] += steps[j]
        try:
            fa, fb = at(lo), at(hi)
        except ParachuteError:
            fa = fb = {}
        for k in base:
            grads[k][j] = (fb.get(k, math.nan) - fa.get(k, math.nan)) / (2 * steps[j])
    rng = np.random.default_rng(seed)
    draws: list[dict[str, float]] = []
    if samples > 0 and n:
        lcov = np.linalg.cholesky(cov + 1e-18 * np.eye(n))
        for _ in range(samples):
            th = theta + lcov @ rng.standard_normal(n)
            if lower is not None:
                th = np.maximum(th, lower)
            try:
                draws.append(at(th))
            except ParachuteError:
                continue
    out: dict[str, Any] = {}
    for k, v in base.items():
        g = grads[k]
        lin = math.sqrt(max(float(g @ cov @ g), 0.0)) if np.all(np.isfinite(g)) and n else math.nan
        vals = np.array([d[k] for d in draws if k in d and math.isfinite(d[k])])
        out[k] = {"value": v, "std_linearized": lin,
                  "mean_sampled": float(np.mean(vals)) if vals.size else math.nan,
                  "std_sampled": float(np.std(vals, ddof=1)) if vals.size > 1 else math.nan,
                  "samples": int(vals.size)}
    out["stable_fraction"] = (float(np.mean([d["stable"] for d in draws])) if draws else math.nan)
    return out


def margins_with_uncertainty(system: System, values: Mapping[str, float], cov: Array,
                             names: Sequence[str], *, altitude_m: float, samples: int = 100,
                             seed: int = 0, builder: SystemBuilder = system_with,
                             progress: Callable[[], None] | None = None) -> dict[str, Any]:
    """{figure: {value, std_linearized, mean_sampled, std_sampled}} plus ``stable_fraction``.

    ``cov``: covariance of the optimiser coordinates of ``names`` (only its finite block is
    used; parameters outside it stay at their values)."""
    names = list(names)
    keep = [i for i in range(len(names)) if np.isfinite(cov[i, i])]
    sub = [names[i] for i in keep]
    c = cov[np.ix_(keep, keep)] if keep else np.zeros((0, 0))
    theta = to_coordinates(sub, values)

    def at(th: Array) -> dict[str, float]:
        if progress:
            progress()
        return figures(builder(system, {**values, **from_coordinates(sub, th)}), altitude_m=altitude_m)

    steps = np.array([1e-3 if PARAMETERS[n].log else 1e-3 * max(abs(theta[j]), 0.1)
                      for j, n in enumerate(sub)])
    lower = np.array([math.log(PARAMETERS[n].lower) if PARAMETERS[n].log else PARAMETERS[n].lower
                      for n in sub])
    return propagate(at, theta, c, steps, samples=samples, seed=seed, lower=lower)
