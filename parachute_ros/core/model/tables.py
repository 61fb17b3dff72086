"""Interpolated coefficient tables.

* :class:`CoefficientTable` -- a function of one variable (CN(alpha), CT(alpha)), shape-preserving
  piecewise-cubic Hermite (PCHIP, Fritsch-Carlson) so that it is C1: the numerical linearisation
  and the trim search need a continuous slope. Coefficients are computed once with SciPy and
  evaluated with NumPy (vectorised, no SciPy call in the hot path). Outside the breakpoints the
  value is held at the end value (no extrapolation).
* :class:`GridTable2D` -- interpolating bicubic spline on a rectangular grid (k11, k33 over delta
  and alpha), the query clamped into the grid: the tensor product of two not-a-knot cubic
  interpolating splines (C2; along an axis with 2 or 3 points the spline degenerates to the
  line or parabola through them). This is the same surface as FITPACK's ``RectBivariateSpline``
  with ``s=0`` (equal to rounding, checked in the tests), stored as one bicubic polynomial per
  grid cell (``patches``), so that NumPy and the compiled kernels of :mod:`.kernel` evaluate it
  with the same arithmetic. A smooth surface matters: a bilinear one has kinks that stall both
  the apparent-mass iteration and the adaptive integrator.
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import CubicSpline, PchipInterpolator

from parachute_ros.core.errors import ConfigError


def _as_vector(values: object, name: str) -> NDArray[np.float64]:
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError) as err:
        raise ConfigError(f"{name}: expected a list of numbers, got {values!r}") from err
    if arr.ndim != 1 or arr.size < 2:
        raise ConfigError(f"{name}: expected a list of at least 2 numbers, got {values!r}")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name}: values must be finite, got {arr.tolist()!r}")
    return arr


def check_increasing(x: NDArray[np.float64], name: str) -> None:
    """Raise :class:`ConfigError` unless ``x`` is strictly increasing."""
    dx = np.diff(x)
    if np.any(dx <= 0):
        i = int(np.argmax(dx <= 0))
        raise ConfigError(
            f"{name}: breakpoints must be strictly increasing, got {float(x[i])!r} then {float(x[i + 1])!r} "
            f"at index {i + 1}"
        )


@dataclass(frozen=True)
class CoefficientTable:
    """y(x) as a C1 piecewise cubic over strictly increasing breakpoints ``x``.

    ``odd``/``even`` with ``x[0] == 0`` mirror the table to negative x (CN is odd in alpha,
    CT even), so users only tabulate 0..alpha_max.
    """

    x: NDArray[np.float64]
    y: NDArray[np.float64]
    name: str = "table"
    _coef: NDArray[np.float64] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        check_increasing(self.x, f"{self.name}.x")
        if self.x.shape != self.y.shape:
            raise ConfigError(
                f"{self.name}: {self.x.size} breakpoints but {self.y.size} values"
            )
        pchip = PchipInterpolator(self.x, self.y, extrapolate=False)
        object.__setattr__(self, "_coef", np.ascontiguousarray(pchip.c))

    @classmethod
    def from_samples(
        cls, x: object, y: object, *, name: str, symmetry: str | None = None
    ) -> CoefficientTable:
        """Build from raw lists. ``symmetry`` is ``"odd"``, ``"even"`` or ``None``."""
        xa = _as_vector(x, f"{name}.x")
        ya = _as_vector(y, f"{name}.y")
        if xa.shape != ya.shape:
            raise ConfigError(f"{name}: {xa.size} breakpoints but {ya.size} values")
        check_increasing(xa, f"{name}.x")
        if symmetry is not None and xa[0] == 0.0:
            if symmetry == "odd":
                if abs(ya[0]) > 1e-12:
                    raise ConfigError(f"{name}: an odd table must be 0 at x = 0, got {ya[0]!r}")
                xa, ya = np.concatenate([-xa[:0:-1], xa]), np.concatenate([-ya[:0:-1], ya])
            elif symmetry == "even":
                xa, ya = np.concatenate([-xa[:0:-1], xa]), np.concatenate([ya[:0:-1], ya])
            else:
                raise ConfigError(f"{name}: symmetry must be 'odd', 'even' or None, got {symmetry!r}")
        return cls(xa, ya, name=name)

    @property
    def coefficients(self) -> NDArray[np.float64]:
        """Piecewise-cubic coefficients, shape (4, len(x) - 1), highest power first, in t = x - x_i."""
        return self._coef

    def __call__(self, x: ArrayLike) -> NDArray[np.float64]:
        # ufunc clamping: np.clip is several times slower on small arrays (NaN stays NaN)
        xv = np.minimum(np.maximum(np.asarray(x, dtype=float), self.x[0]), self.x[-1])
        i = np.minimum(np.searchsorted(self.x, xv, side="right") - 1, self.x.size - 2)
        t = xv - self.x[i]
        c = self._coef
        return np.asarray(((c[0, i] * t + c[1, i]) * t + c[2, i]) * t + c[3, i], dtype=float)

    def derivative(self, x: ArrayLike) -> NDArray[np.float64]:
        """dy/dx (0 outside the breakpoints, where the table is held constant)."""
        xr = np.asarray(x, dtype=float)
        xv = np.clip(xr, self.x[0], self.x[-1])
        i = np.clip(np.searchsorted(self.x, xv, side="right") - 1, 0, self.x.size - 2)
        t = xv - self.x[i]
        c = self._coef
        d = (3.0 * c[0, i] * t + 2.0 * c[1, i]) * t + c[2, i]
        return np.where((xr < self.x[0]) | (xr > self.x[-1]), 0.0, d)


def _cardinal_spline(grid: NDArray[np.float64]) -> NDArray[np.float64]:
    """Piecewise coefficients (4, n - 1, n) of the n not-a-knot cardinal splines on ``grid``.

    Column j is the interpolating spline of the j-th unit vector, so any interpolant on the grid
    is a linear combination of the columns with the data values as weights.
    """
    return np.asarray(CubicSpline(grid, np.eye(grid.size), axis=0, bc_type="not-a-knot").c)


@dataclass(frozen=True)
class GridTable2D:
    """z(x, y) on a rectangular grid: bicubic not-a-knot spline, clamped into the grid.

    ``z.shape == (len(x), len(y))``. ``patches[i, j, a, b]`` is the coefficient of
    ``(x - x_i)**(3 - a) * (y - y_j)**(3 - b)`` in grid cell (i, j).
    """

    x: NDArray[np.float64]
    y: NDArray[np.float64]
    z: NDArray[np.float64]
    name: str = "grid"
    patches: NDArray[np.float64] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        check_increasing(self.x, f"{self.name}.x")
        check_increasing(self.y, f"{self.name}.y")
        if self.z.shape != (self.x.size, self.y.size):
            raise ConfigError(
                f"{self.name}: values have shape {self.z.shape}, expected "
                f"({self.x.size}, {self.y.size}) = (len(x), len(y))"
            )
        if not np.all(np.isfinite(self.z)):
            raise ConfigError(f"{self.name}: values must be finite")
        cx, cy = _cardinal_spline(self.x), _cardinal_spline(self.y)
        patches = np.einsum("aiI,IJ,bjJ->ijab", cx, self.z, cy)
        object.__setattr__(self, "patches", np.ascontiguousarray(patches))

    def locate(self, xq: ArrayLike, yq: ArrayLike) -> tuple[NDArray[np.intp], NDArray[np.float64],
                                                          NDArray[np.float64]]:
        """(flat cell index i * (len(y) - 1) + j, x - x_i, y - y_j) of each query, clamped."""
        # ufunc clamping (np.clip is several times slower on small arrays; NaN stays NaN)
        xv = np.minimum(np.maximum(np.asarray(xq, dtype=float), self.x[0]), self.x[-1])
        yv = np.minimum(np.maximum(np.asarray(yq, dtype=float), self.y[0]), self.y[-1])
        if xv.shape != yv.shape:
            xv, yv = np.broadcast_arrays(xv, yv)
        i = np.minimum(np.searchsorted(self.x, xv, side="right") - 1, self.x.size - 2)
        j = np.minimum(np.searchsorted(self.y, yv, side="right") - 1, self.y.size - 2)
        return i * (self.y.size - 1) + j, xv - self.x[i], yv - self.y[j]

    def flat_patches(self) -> NDArray[np.float64]:
        """Patches as (cells, 1, 4, 4), the layout of :func:`evaluate_patches`."""
        return self.patches.reshape(-1, 1, 4, 4)

    def __call__(self, xq: ArrayLike, yq: ArrayLike) -> NDArray[np.float64]:
        cell, tx, ty = self.locate(xq, yq)
        return evaluate_patches(self.flat_patches(), cell, tx, ty)[..., 0]


_EXPONENTS = np.array([3.0, 2.0, 1.0, 0.0])


def evaluate_patches(flat: NDArray[np.float64], cell: NDArray[np.intp], tx: NDArray[np.float64],
                     ty: NDArray[np.float64]) -> NDArray[np.float64]:
    """Values (..., m) of m bicubic surfaces sharing a grid, ``flat`` of shape (cells, m, 4, 4).

    sum_a tx^(3-a) sum_b c[a, b] ty^(3-b), the order the compiled kernel uses too.
    """
    c = flat[cell]  # (..., m, 4, 4)
    py = np.power(np.asarray(ty)[..., None], _EXPONENTS)  # (..., 4)
    px = np.power(np.asarray(tx)[..., None], _EXPONENTS)
    rows = np.matmul(c, py[..., None, :, None])[..., 0]  # (..., m, 4)
    return np.asarray(np.sum(rows * px[..., None, :], axis=-1), dtype=float)


def read_csv_columns(path: Path, columns: Sequence[str]) -> dict[str, NDArray[np.float64]]:
    """Read named numeric columns from a CSV file with a header row (``#`` lines are comments)."""
    try:
        with path.open(newline="") as fh:
            rows = [r for r in csv.reader(fh) if r and not r[0].lstrip().startswith("#")]
    except OSError as err:
        raise ConfigError(f"cannot read table file {str(path)!r}: {err.strerror}") from err
    if not rows:
        raise ConfigError(f"{path}: empty CSV table")
    header = [h.strip() for h in rows[0]]
    out: dict[str, NDArray[np.float64]] = {}
    for col in columns:
        if col not in header:
            raise ConfigError(f"{path}: missing column {col!r}; the header has {header!r}")
        k = header.index(col)
        try:
            out[col] = np.array([float(r[k]) for r in rows[1:]])
        except (ValueError, IndexError) as err:
            raise ConfigError(f"{path}: column {col!r} has a non-numeric or missing value") from err
    return out
