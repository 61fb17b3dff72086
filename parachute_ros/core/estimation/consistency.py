"""Chi-square bands and gates of the filter's NIS (the gate of each update, the health band).

For a consistent filter the NIS y^T S^-1 y of an m-dimensional innovation is chi-square
distributed with m degrees of freedom; a single sample falls inside the two-sided
``probability`` band [chi2.ppf((1-p)/2), chi2.ppf((1+p)/2)] with probability p.

The quantile is SciPy's ``chi2.ppf`` formula, 2 gammaincinv(dof / 2, p) (the same values), from
``scipy.special``: ``scipy.stats`` costs about a second to import and nothing else here needs it.
"""

from __future__ import annotations

from functools import lru_cache

from scipy.special import gammaincinv


def _ppf(p: float, dof: int) -> float:
    """Quantile of the chi-square distribution with ``dof`` dof at probability p."""
    return 2.0 * float(gammaincinv(dof / 2, p))


@lru_cache(maxsize=64)
def chi2_band(dof: int, probability: float = 0.95) -> tuple[float, float]:
    """Two-sided band holding ``probability`` of a chi-square variable with ``dof`` dof."""
    a = 0.5 * (1.0 - probability)
    return _ppf(a, dof), _ppf(1.0 - a, dof)


@lru_cache(maxsize=64)
def chi2_gate(dof: int, probability: float) -> float:
    """One-sided gate: NIS above this is rejected."""
    return _ppf(probability, dof)
