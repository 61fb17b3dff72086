"""Chi-square bands and gates of the filter's NIS (the gate of each update, the health band).

For a consistent filter the NIS y^T S^-1 y of an m-dimensional innovation is chi-square
distributed with m degrees of freedom; a single sample falls inside the two-sided
``probability`` band [chi2.ppf((1-p)/2), chi2.ppf((1+p)/2)] with probability p.
"""

from __future__ import annotations

from functools import lru_cache

from scipy.stats import chi2


@lru_cache(maxsize=64)
def chi2_band(dof: int, probability: float = 0.95) -> tuple[float, float]:
    """Two-sided band holding ``probability`` of a chi-square variable with ``dof`` dof."""
    a = 0.5 * (1.0 - probability)
    return float(chi2.ppf(a, dof)), float(chi2.ppf(1.0 - a, dof))


@lru_cache(maxsize=64)
def chi2_gate(dof: int, probability: float) -> float:
    """One-sided gate: NIS above this is rejected."""
    return float(chi2.ppf(probability, dof))
