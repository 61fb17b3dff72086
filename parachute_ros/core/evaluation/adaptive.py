"""Bounded adaptive measurement noise by innovation-based covariance matching (offline, per phase).

Mehra (1970) and Myers & Tapley (1976) estimate R from the innovations: for a consistent filter
E[nu nu^T] = H P H^T + R, so the NIS nu^T S^-1 nu has the chi-square distribution with m
degrees of freedom. Here the per-sample noise of each fused sensor (``accel.noise_std``,
``gyro.noise_std``, ``baro.noise_std``, used when the messages give no covariance) is scaled
so that the median NIS over a steady phase equals the chi-square median (the median, not the
mean: gated outliers of real logs have NIS in the thousands), and the phase is run again;
``iterations`` rounds reach the fixed point through the H P H^T part. The variance scale is
bounded to [``low``, ``high``] times the starting value, so a phase the model cannot represent
cannot buy consistency with an arbitrarily large noise: at the bound it stays visible.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.stats import chi2

from parachute_ros.core.estimation.config import EstimatorConfig
from parachute_ros.core.estimation.health import DIMENSIONS
from parachute_ros.core.evaluation.offline import OfflineResult

KEYS = {"accel": "accel.noise_std", "gyro": "gyro.noise_std", "baro": "baro.noise_std"}


def variance_scales(res: OfflineResult, sensors: tuple[str, ...]) -> dict[str, float]:
    """Median NIS over the chi-square median, by sensor with NIS values (unbounded)."""
    out = {}
    for s in sensors:
        k = nis_scale(res.columns[f"nis_{s}"], DIMENSIONS[s])
        if k is not None:
            out[s] = k
    return out


def nis_scale(nis: NDArray[np.float64], dof: int) -> float | None:
    """Median of the finite NIS values over the chi-square median of ``dof`` degrees of freedom
    (the factor by which the innovation covariance is too small); None for fewer than 20."""
    v = nis[np.isfinite(nis)]
    return float(np.median(v) / chi2.median(dof)) if v.size >= 20 else None


def bounded(total: float, *, low: float = 0.25, high: float = 100.0) -> float:
    """A total variance scale clipped to [low, high] (the bound of :func:`adapted_config`)."""
    return min(max(total, low), high)


def adapted_config(cfg: EstimatorConfig, base: EstimatorConfig, res: OfflineResult, sensors: tuple[str, ...],
                   *, low: float = 0.25, high: float = 100.0) -> tuple[EstimatorConfig, dict[str, float]]:
    """``cfg`` with each sensor's noise rescaled by its variance scale (see the module
    docstring), the total scale against ``base`` bounded to [low, high]; and the totals."""
    updates: dict[str, Any] = {}
    totals = {}
    for s, k in variance_scales(res, sensors).items():
        total = (float(cfg[KEYS[s]]) / float(base[KEYS[s]])) ** 2 * k
        total = bounded(total, low=low, high=high)
        totals[s] = total
        updates[KEYS[s]] = float(base[KEYS[s]]) * math.sqrt(total)
    return cfg.with_updates(updates), totals
