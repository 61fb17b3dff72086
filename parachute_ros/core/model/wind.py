"""Wind of the 3-D model: a steady horizontal wind plus optional turbulence (ROS-free).

Frames: the model's earth frame E (x east, y south, z down; see :mod:`.model3d`). The wind is a
function of time only (uniform in space), which is exact for the steady part and the usual
frozen-field simplification for the turbulence over a canopy's size.

* Steady wind: speed W (m/s) from the meteorological direction psi (the direction the wind comes
  FROM, clockwise from north): it blows towards psi + 180 deg, so in ENU
  (east, north) = (-W sin psi, -W cos psi), in E (east, south, down) = (-W sin psi, W cos psi, 0).
* Turbulence: a stand-in for the Dryden model, documented as such: on each of the three E axes an
  independent first-order Gauss-Markov (Ornstein-Uhlenbeck) process with standard deviation
  ``rms`` (m/s) and correlation time T = L / V (length scale L in m, V the mean air speed of the
  descent), i.e. the exponential autocorrelation exp(-|tau| / T) whose spectrum is the first-order
  (Dryden-like) 2 sigma^2 T / (1 + (omega T)^2). It is drawn exactly on a grid of spacing
  min(T / 10, 1 s) from a seeded generator (stationary start) and interpolated by a C2 cubic
  spline, so that the right-hand side of the equations of motion stays smooth for the adaptive
  integrator and the wind has a time derivative (which the apparent-mass terms need). The grid
  keeps the spectrum up to its Nyquist frequency pi / dt >= 10 pi / T, which holds 98 % of the
  variance of the first-order spectrum (1 - 2/pi atan(10 pi)); beyond the grid the last value is
  held.

:class:`WindSeries` carries the arrays the compiled kernel reads (:func:`wind_eval`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import CubicSpline

from parachute_ros.core.errors import ConfigError
from parachute_ros.core.jit import jit

Array = NDArray[np.float64]
MAX_GRID_STEP_S = 1.0


@dataclass(frozen=True, kw_only=True)
class WindOptions:
    speed_mps: float = 0.0  # steady horizontal wind, m/s
    direction_deg: float = 0.0  # deg, where it comes from, clockwise from north
    turbulence_mps: float = 0.0  # rms per axis, m/s (0: none)
    length_scale_m: float = 100.0  # m, turbulence length scale L (T = L / V)
    seed: int = 0  # turbulence draws

    def validate(self) -> None:
        for name, value in (("speed_mps", self.speed_mps), ("turbulence_mps", self.turbulence_mps)):
            if not math.isfinite(value) or value < 0.0:
                raise ConfigError(f"wind.{name}: must be a finite number >= 0, got {value!r}")
        if not math.isfinite(self.direction_deg):
            raise ConfigError(f"wind.direction_deg: must be finite, got {self.direction_deg!r}")
        if not math.isfinite(self.length_scale_m) or self.length_scale_m <= 0.0:
            raise ConfigError(f"wind.length_scale_m: must be a finite number > 0, got {self.length_scale_m!r}")

    @property
    def active(self) -> bool:
        return self.speed_mps > 0.0 or self.turbulence_mps > 0.0


class WindSeries(NamedTuple):
    steady: Array  # (3,) steady wind in E, m/s
    x: Array  # (n,) spline breakpoints, s
    c: Array  # (3, 4, n - 1) spline coefficients per E axis (scipy PPoly layout), m/s


def steady_wind_e(speed_mps: float, direction_deg: float) -> Array:
    """Steady wind vector in E (east, south, down), m/s, from speed and 'from' direction."""
    psi = math.radians(direction_deg)
    return np.array([-speed_mps * math.sin(psi), speed_mps * math.cos(psi), 0.0])


def wind_series(opts: WindOptions, *, duration_s: float, airspeed_mps: float) -> WindSeries:
    """The wind of a run of ``duration_s`` (s) at mean air speed ``airspeed_mps`` (m/s)."""
    opts.validate()
    steady = steady_wind_e(opts.speed_mps, opts.direction_deg)
    if opts.turbulence_mps <= 0.0:
        return WindSeries(steady, np.array([0.0, 1.0]), np.zeros((3, 4, 1)))
    if not math.isfinite(airspeed_mps) or airspeed_mps <= 0.0:
        raise ConfigError(f"wind: the mean air speed must be > 0 for turbulence, got {airspeed_mps!r}")
    t_corr = opts.length_scale_m / airspeed_mps
    dt = min(t_corr / 10.0, MAX_GRID_STEP_S)
    n = math.ceil(max(duration_s, dt) / dt) + 2
    x = dt * np.arange(n)
    rng = np.random.default_rng(np.random.SeedSequence(opts.seed).spawn(1)[0])
    a = math.exp(-dt / t_corr)
    b = opts.turbulence_mps * math.sqrt(1.0 - a * a)
    noise = rng.normal(0.0, 1.0, (n, 3))
    g = np.empty((n, 3))
    g[0] = opts.turbulence_mps * noise[0]
    for k in range(1, n):
        g[k] = a * g[k - 1] + b * noise[k]
    c = np.stack([CubicSpline(x, g[:, j], bc_type="natural").c for j in range(3)])
    return WindSeries(steady, np.ascontiguousarray(x), np.ascontiguousarray(c))


@jit
def wind_eval(steady: Array, x: Array, c: Array, t: float, out: Array) -> None:
    """Wind (out[0:3], m/s) and its time derivative (out[3:6], m/s^2) in E at time t (s)."""
    n = x.size
    if t <= x[0] or t >= x[n - 1]:
        tv = x[0] if t <= x[0] else x[n - 1]
        inside = False
    else:
        tv = t
        inside = True
    i = min(max(int(np.searchsorted(x, tv, side="right")) - 1, 0), n - 2)
    s = tv - x[i]
    for k in range(3):
        c0, c1, c2, c3 = c[k, 0, i], c[k, 1, i], c[k, 2, i], c[k, 3, i]
        out[k] = steady[k] + ((c0 * s + c1) * s + c2) * s + c3
        out[3 + k] = (3.0 * c0 * s + 2.0 * c1) * s + c2 if inside else 0.0
