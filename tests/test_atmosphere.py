"""Standard atmosphere: the published values and the interpolation error against ambiance."""

from __future__ import annotations

import numpy as np
import pytest
from ambiance import Atmosphere

from parachute_ros.core.errors import ConfigError
from parachute_ros.core.model import atmosphere


@pytest.mark.parametrize(("h", "rho"), [(0.0, 1.2250), (1000.0, 1.1117), (5000.0, 0.7364)])
def test_density_matches_the_icao_reference_values(h: float, rho: float) -> None:
    assert float(atmosphere.density(h)) == pytest.approx(rho, abs=1e-4)


def test_interpolation_error_below_1e9_relative() -> None:
    h = np.random.default_rng(1).uniform(-900.0, 31000.0, 2000)
    ref = Atmosphere(h)
    assert np.max(np.abs(atmosphere.density(h) / ref.density - 1)) < 1e-9
    assert np.max(np.abs(atmosphere.pressure(h) / ref.pressure - 1)) < 1e-9


def test_altitude_from_pressure_inverts_pressure() -> None:
    h = np.linspace(-500.0, 30000.0, 777)
    assert np.max(np.abs(atmosphere.altitude_from_pressure(atmosphere.pressure(h)) - h)) < 1e-3


def test_out_of_range_altitude_is_an_error_naming_the_value() -> None:
    with pytest.raises(ConfigError, match=r"altitude 40000.0 m is outside"):
        atmosphere.density(40000.0)
    assert np.isfinite(atmosphere.density_clamped(np.array([np.nan, 1e9, -1e9]))).all()
