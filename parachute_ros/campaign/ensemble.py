"""Monte Carlo consistency of an ensemble of runs: the average NEES against its chi-square band.

Bar-Shalom, Li & Kirubarajan, "Estimation with Applications to Tracking and Navigation" (2001),
sec. 5.4.2: over M independent runs of a consistent filter the average NEES at a sample,
(1/M) sum_i NEES_i, is 1/M times a chi-square variable with M k degrees of freedom (k: the state
dimension). Its two-sided band is chi2.ppf([(1-p)/2, (1+p)/2], M k) / M; for k = 4, M = 12,
p = 0.95: 2.56-5.75. The runs are aligned by sample index (the synthetic drops share one clock)
and truncated to the shortest.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.estimation.consistency import chi2_band

Array = NDArray[np.float64]


@dataclass(frozen=True)
class EnsembleNees:
    runs: int  # M
    samples: int  # common length of the runs
    dof: int  # k, per run
    mean: float  # mean over the samples of the average NEES
    band: tuple[float, float]  # band of the average NEES, chi2.ppf(., M k) / M
    in_band_fraction: float  # fraction of samples whose average NEES lies in the band
    below_band_fraction: float  # ... below it (cautious), the rest above (overconfident)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["band"] = list(self.band)
        return d


def average_nees(runs: Sequence[Array]) -> Array:
    """Per sample mean over the runs of their NEES series (truncated to the shortest run)."""
    n = min(np.asarray(r).shape[0] for r in runs)
    out: Array = np.mean(np.stack([np.asarray(r, dtype=float)[:n] for r in runs]), axis=0)
    return out


def ensemble_nees(runs: Sequence[Array], *, dof: int = 4, probability: float = 0.95) -> EnsembleNees:
    """The Monte Carlo NEES test of the module docstring over ``runs`` (per-run NEES series of a
    ``dof``-dimensional state); raises ValueError without runs."""
    if not runs:
        raise ValueError("ensemble_nees: no runs")
    avg = average_nees(runs)
    m = len(runs)
    lo, hi = chi2_band(dof * m, probability)
    band = (lo / m, hi / m)
    if avg.size == 0:
        return EnsembleNees(m, 0, dof, math.nan, band, math.nan, math.nan)
    return EnsembleNees(m, int(avg.size), dof, float(np.mean(avg)), band,
                        float(np.mean((avg >= band[0]) & (avg <= band[1]))), float(np.mean(avg < band[0])))


def spread(values: Sequence[Mapping[str, float]]) -> dict[str, dict[str, float]]:
    """Per key of the mappings (e.g. RMS errors per run): mean, std, min, max over the runs."""
    out: dict[str, dict[str, float]] = {}
    for key in values[0] if values else ():
        v = np.array([float(d[key]) for d in values], dtype=float)
        v = v[np.isfinite(v)]
        out[key] = ({"mean": float(np.mean(v)), "std": float(np.std(v)), "min": float(np.min(v)),
                     "max": float(np.max(v))} if v.size else dict.fromkeys(("mean", "std", "min", "max"), math.nan))
    return out
