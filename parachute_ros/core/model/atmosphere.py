"""Standard atmosphere (ICAO 1993 via the ``ambiance`` library).

``ambiance.Atmosphere`` costs about 0.2 ms per scalar call, far too slow inside an ODE right-hand
side or a UKF evaluated thousands of times per second. The library is therefore sampled once, on a
1 m grid from -1 km to 32 km geometric altitude, and log-density / log-pressure are linearly
interpolated. The interpolation error is below 1e-9 relative (checked in the tests against
``ambiance`` directly). Outside the grid the functions raise, they never extrapolate.

Altitudes are geometric, metres above mean sea level; pressure in Pa; density in kg/m^3.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from ambiance import Atmosphere
from numpy.typing import ArrayLike, NDArray

from parachute_ros.core.errors import ConfigError

H_MIN_M = -1000.0
H_MAX_M = 32000.0
_STEP_M = 1.0
G0 = 9.80665  # standard gravity, m/s^2 (ICAO 1993)


@lru_cache(maxsize=1)
def _grid() -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    h = np.arange(H_MIN_M, H_MAX_M + _STEP_M, _STEP_M)
    atm = Atmosphere(h)
    return h, np.log(np.asarray(atm.density, dtype=float)), np.log(np.asarray(atm.pressure, dtype=float))


def _check_range(h: NDArray[np.float64], name: str) -> None:
    if not np.all(np.isfinite(h)):
        raise ConfigError(f"{name}: altitude must be finite, got {h!r}")
    if np.any(h < H_MIN_M) or np.any(h > H_MAX_M):
        bad = h[(h < H_MIN_M) | (h > H_MAX_M)]
        raise ConfigError(
            f"{name}: altitude {float(bad.flat[0]):.1f} m is outside the standard-atmosphere "
            f"range [{H_MIN_M:.0f}, {H_MAX_M:.0f}] m"
        )


def _lookup(altitude_m: ArrayLike, column: int, *, name: str | None) -> NDArray[np.float64]:
    """exp of the interpolated log column (1: density, 2: pressure); ``name=None`` clamps."""
    h = np.asarray(altitude_m, dtype=float)
    if name is None:
        h = np.clip(np.nan_to_num(h), H_MIN_M, H_MAX_M)
    else:
        _check_range(h, name)
    grid = _grid()
    out: NDArray[np.float64] = np.exp(np.interp(h, grid[0], grid[column]))
    return out


def density(altitude_m: ArrayLike) -> NDArray[np.float64]:
    """Air density in kg/m^3 at geometric altitude ``altitude_m`` (m above MSL)."""
    return _lookup(altitude_m, 1, name="density")


def density_clamped(altitude_m: ArrayLike) -> NDArray[np.float64]:
    """Air density, clamping the altitude into the table range (for filters: never raises)."""
    return _lookup(altitude_m, 1, name=None)


def pressure(altitude_m: ArrayLike) -> NDArray[np.float64]:
    """Static pressure in Pa at geometric altitude ``altitude_m`` (m above MSL)."""
    return _lookup(altitude_m, 2, name="pressure")


def pressure_clamped(altitude_m: ArrayLike) -> NDArray[np.float64]:
    """Static pressure in Pa, clamping the altitude into the table range (never raises)."""
    return _lookup(altitude_m, 2, name=None)


def altitude_from_pressure(pressure_pa: ArrayLike) -> NDArray[np.float64]:
    """Geometric altitude in m above MSL for a static pressure in Pa (inverse of :func:`pressure`)."""
    p = np.asarray(pressure_pa, dtype=float)
    grid_h, _, log_p = _grid()
    p_lo, p_hi = float(np.exp(log_p[-1])), float(np.exp(log_p[0]))
    if not np.all(np.isfinite(p)) or np.any(p < p_lo) or np.any(p > p_hi):
        raise ConfigError(
            f"pressure: {p!r} Pa is outside the standard-atmosphere range [{p_lo:.1f}, {p_hi:.1f}] Pa"
        )
    # log_p decreases with h: interpolate on the reversed arrays.
    out: NDArray[np.float64] = np.interp(np.log(p), log_p[::-1], grid_h[::-1])
    return out
