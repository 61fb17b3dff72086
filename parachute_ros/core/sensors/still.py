"""Still segments of a log and the Allan deviation of a sensor over one.

A sample belongs to a *still* stretch (a store on the pad, on the ground before a drop, hanging
from a crane) when, over a window of ``window_s`` around it, the specific force has a magnitude
within ``accel_tol_mps2`` of g and varies by less than ``accel_std_mps2`` per axis, and the
angular rate stays below ``gyro_tol_rps``. Without an IMU a barometer stretch is still when its
pressure varies by less than ``pressure_std_pa`` over the window and drifts by less than
``pressure_rate_pa_s`` (a descent at 1 m/s changes the pressure by about 12 Pa/s).

The Allan deviation (overlapping, IEEE Std 952 / 1554) of a white noise with per-sample std
sigma at rate f_s is sigma / sqrt(m) at tau = m / f_s: ``adev * sqrt(tau)`` is flat, and equals
the angle/velocity random walk N = sigma / sqrt(f_s); the one-sided density of a data sheet is
N sqrt(2) (core/sensors/models.py: sigma = noise_density sqrt(f_s / 2)).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
G0 = 9.80665


@dataclass(frozen=True)
class StillCriteria:
    window_s: float = 1.0
    accel_tol_mps2: float = 0.5  # | |f| - g | of the window mean
    accel_std_mps2: float = 0.3  # per-axis std within the window
    gyro_tol_rps: float = 0.05  # |mean rate| + std per axis (about 3 deg/s)
    pressure_std_pa: float = 20.0
    pressure_rate_pa_s: float = 6.0  # about 0.5 m/s of altitude change
    min_duration_s: float = 3.0


def _window_stats(t: Array, x: Array, window_s: float) -> tuple[Array, Array]:
    """Mean and std of x (N, k) over a centred window of each sample (cumulative sums)."""
    lo = np.searchsorted(t, t - 0.5 * window_s, side="left")
    hi = np.searchsorted(t, t + 0.5 * window_s, side="right")
    c1 = np.vstack([np.zeros((1, x.shape[1])), np.cumsum(x, axis=0)])
    c2 = np.vstack([np.zeros((1, x.shape[1])), np.cumsum(x * x, axis=0)])
    n = (hi - lo)[:, None].astype(float)
    mean = (c1[hi] - c1[lo]) / n
    var = np.maximum((c2[hi] - c2[lo]) / n - mean * mean, 0.0)
    return mean, np.sqrt(var)


def still_imu_mask(t: Array, accel: Array, gyro: Array, crit: StillCriteria = StillCriteria()
                   ) -> NDArray[np.bool_]:
    """Per IMU sample (t s, accel m/s^2 (N, 3), gyro rad/s (N, 3)): in a still window."""
    if t.size == 0:
        return np.zeros(0, dtype=bool)
    am, asd = _window_stats(t, accel, crit.window_s)
    gm, gsd = _window_stats(t, gyro, crit.window_s)
    ok = np.abs(np.linalg.norm(am, axis=1) - G0) < crit.accel_tol_mps2
    ok &= np.all(asd < crit.accel_std_mps2, axis=1)
    ok &= np.all(np.abs(gm) + gsd < crit.gyro_tol_rps, axis=1)
    return np.asarray(ok, dtype=bool)


def still_baro_mask(t: Array, p: Array, crit: StillCriteria = StillCriteria()) -> NDArray[np.bool_]:
    """Per barometer sample (t s, p Pa): in a window of near-constant pressure."""
    if t.size == 0:
        return np.zeros(0, dtype=bool)
    _, sd = _window_stats(t, p[:, None], crit.window_s)
    rate = np.abs(np.gradient(_window_stats(t, p[:, None], crit.window_s)[0][:, 0], t)) \
        if t.size > 1 else np.zeros(1)
    return np.asarray((sd[:, 0] < crit.pressure_std_pa) & (rate < crit.pressure_rate_pa_s), dtype=bool)


def on_stamps(t_src: Array, mask: NDArray[np.bool_], t: Array) -> NDArray[np.bool_]:
    """``mask`` of samples at ``t_src`` carried to stamps ``t`` (the latest at or before, else
    the first); False where ``t_src`` is empty."""
    if t_src.size == 0:
        return np.zeros(t.size, dtype=bool)
    idx = np.clip(np.searchsorted(t_src, t, side="right") - 1, 0, t_src.size - 1)
    return np.asarray(mask[idx], dtype=bool)


def runs(t: Array, mask: NDArray[np.bool_], *, min_duration_s: float, max_gap_s: float = 0.5
         ) -> list[tuple[int, int]]:
    """(first, last + 1) index ranges where ``mask`` holds for at least ``min_duration_s``, a run
    broken by a stamp gap above ``max_gap_s``; longest first."""
    out: list[tuple[int, int]] = []
    start = None
    for k in range(t.size + 1):
        inside = k < t.size and bool(mask[k]) and (start is None or t[k] - t[k - 1] <= max_gap_s)
        if inside and start is None:
            start = k
        elif not inside and start is not None:
            if t[k - 1] - t[start] >= min_duration_s:
                out.append((start, k))
            start = k if k < t.size and bool(mask[k]) else None
    return sorted(out, key=lambda r: -(t[r[1] - 1] - t[r[0]]))


def allan_deviation(x: Array, rate_hz: float, *, max_fraction: float = 0.1) -> tuple[Array, Array]:
    """Overlapping Allan deviation of samples ``x`` (N,) at ``rate_hz``: (tau s, adev) at
    m = 1, 2, 4, ... samples up to ``max_fraction`` of the record."""
    n = x.size
    theta = np.concatenate([[0.0], np.cumsum(x)]) / rate_hz
    taus, adevs = [], []
    m = 1
    while m <= max(1, int(n * max_fraction)) and 2 * m < n:
        tau = m / rate_hz
        d = theta[2 * m:] - 2.0 * theta[m:-m] + theta[:-2 * m]
        adevs.append(float(np.sqrt(np.mean(d * d) / (2.0 * tau * tau))))
        taus.append(tau)
        m *= 2
    return np.array(taus), np.array(adevs)


def noise_density_from_allan(x: Array, rate_hz: float) -> float:
    """One-sided white-noise density (unit/sqrt(Hz)) from the short-tau Allan deviation (median
    of adev sqrt(2 tau) at m = 1, 2, 4)."""
    tau, adev = allan_deviation(x - np.mean(x), rate_hz)
    k = min(3, tau.size)
    if k == 0:
        raise ValueError("too few samples for an Allan deviation")
    return float(np.median(adev[:k] * np.sqrt(2.0 * tau[:k])))


def highpass_density(x: Array, rate_hz: float) -> float:
    """One-sided white-noise density from the second differences of ``x`` (robust: MAD), for a
    record in motion: x[k+1] - 2 x[k] + x[k-1] of a white noise has variance 6 sigma^2. An upper
    bound: motion faster than the sampling counts as noise."""
    d2 = np.diff(x, 2)
    sigma = 1.4826 * float(np.median(np.abs(d2 - np.median(d2)))) / np.sqrt(6.0)
    return float(sigma / np.sqrt(rate_hz / 2.0))
