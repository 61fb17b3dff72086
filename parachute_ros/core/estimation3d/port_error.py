"""The barometer's port error of one steady phase, from the phase's own pressure samples.

A static port on a section tumbling or swinging under a parachute sees the flow: its pressure
departs from the static pressure of the descent by tens to hundreds of Pa, correlated over
about a second, on top of the sensor's white noise. :func:`port_error_from_data` models that
departure as a first-order Gauss-Markov process (time constant tau, stationary std sigma) plus
white noise, the model of the 3-D filter's ``baro_bias`` state with ``baro_bias_tau_s > 0``
(:class:`.config.Config3D`):

* the residual r of the pressure about a smooth descent (a least-squares polynomial of degree
  :data:`TREND_DEGREE` in time over the phase; a steady descent's pressure is smooth on the
  phase's scale), on a uniform grid of the median sample spacing dt;
* its autocovariance C(k) at lag k dt: C(0) = sigma^2 + sigma_w^2 (the white part only at lag
  0), C(k) = sigma^2 exp(-k dt / tau) for k >= 1;
* tau from the lag at which C falls to C(1) / e (log-linear between the lags around it), bounded
  to [:data:`TAU_MIN_SAMPLES` dt, the phase's duration / :data:`TAU_MAX_FRACTION`]: a longer
  correlation cannot be told from the trend; sigma^2 = C(1) exp(dt / tau), the white std
  sigma_w from C(0) - sigma^2; the variance the trend's fit took from the error added back
  (:func:`port_error_from_data`).

The real descent's own departures from the trend (the section's swing moves its altitude too)
are in r as well: the estimate bounds the port error from above, and the filter, which also
sees the IMU, splits the two.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
TREND_DEGREE = 3
TAU_MIN_SAMPLES = 2.0
TAU_MAX_FRACTION = 5.0
MIN_SAMPLES = 50


@dataclass(frozen=True)
class PortError:
    tau_s: float  # s, correlation time of the port error
    std_pa: float  # Pa, its stationary standard deviation
    white_std_pa: float  # Pa, the white part per sample (the sensor's noise in flight)
    residual_std_pa: float  # Pa, std of the pressure about the smooth descent (both parts)


def detrended(t: Array, pressure: Array, degree: int = TREND_DEGREE) -> tuple[Array, float]:
    """(residual of the pressure (Pa) about its least-squares polynomial in time, on a uniform
    grid of the median spacing; that spacing dt in s)."""
    dt = float(np.median(np.diff(t)))
    grid = np.arange(t[0], t[-1] + 0.5 * dt, dt)
    p = np.interp(grid, t, pressure)
    s = (grid - grid[0]) / max(grid[-1] - grid[0], dt)  # [0, 1]: a well-conditioned fit
    coef = np.polynomial.polynomial.polyfit(s, p, degree)
    return np.asarray(p - np.polynomial.polynomial.polyval(s, coef), dtype=float), dt


def autocovariance(r: Array, max_lag: int) -> Array:
    """C(0..max_lag) of ``r`` (its mean removed; biased estimate, the divisor n)."""
    d = r - float(np.mean(r))
    n = d.size
    return np.array([float(d[:n - k] @ d[k:]) / n for k in range(max_lag + 1)])


def _crossing(c: Array, dt: float, tau_max: float) -> float:
    """tau (s) of autocovariance ``c``: the lag after lag 1 at which c falls to c[1] / e
    (log-linear between the lags around it), ``tau_max`` when it does not within ``c``."""
    below = np.flatnonzero(c[1:] <= c[1] / math.e)
    if not below.size:
        return tau_max
    k = int(below[0]) + 1  # c[k] <= c[1] / e < c[k - 1]
    lo, hi = math.log(c[k - 1] / c[1]), math.log(max(c[k], 1e-300 * c[1]) / c[1])
    frac = (-1.0 - lo) / (hi - lo) if hi < lo else 1.0
    return (k - 2 + frac) * dt


def port_error_from_data(t: Array, pressure: Array, *, iterations: int = 1) -> PortError | None:
    """The port error of a phase's pressure samples (stamps ``t`` s, ``pressure`` Pa; module
    docstring); None when the phase has fewer than :data:`MIN_SAMPLES` samples or its residual
    shows no correlated part (C(1) <= 0).

    The trend's fit also takes the error's slowest part: over a phase of duration T a fit of
    d + 1 coefficients removes about (d + 1) S(0) / T of variance at every short lag, S(0) =
    2 sigma^2 tau the error's spectral density at zero frequency; that constant is added back,
    computed from the uncorrected tau and sigma (``iterations`` = 1 round: on simulated errors,
    tau 0.3-1 s in 20-35 s, the bias of tau goes from -25 % to -5 %; further rounds feed the
    noisy tau back into its own correction and diverge where 2 (d + 1) tau / T nears 1)."""
    t, pressure = np.asarray(t, dtype=float), np.asarray(pressure, dtype=float)
    if t.size < MIN_SAMPLES:
        return None
    r, dt = detrended(t, pressure)
    duration = float(t[-1] - t[0])
    tau_max = duration / TAU_MAX_FRACTION
    max_lag = max(2, min(r.size // 2, math.ceil(tau_max / dt) + 1))
    c_hat = autocovariance(r, max_lag)
    if not c_hat[1] > 0.0:
        return None
    lost = 0.0
    for _ in range(iterations + 1):
        c = c_hat + lost
        tau = min(max(_crossing(c, dt, tau_max), TAU_MIN_SAMPLES * dt), tau_max)
        var = min(float(c[1]) * math.exp(dt / tau), float(c[0]))
        lost = 2.0 * (TREND_DEGREE + 1) * var * tau / duration
    return PortError(tau_s=tau, std_pa=math.sqrt(var), white_std_pa=math.sqrt(max(float(c[0]) - var, 0.0)),
                     residual_std_pa=math.sqrt(float(c_hat[0])))
