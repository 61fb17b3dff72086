"""Apparent-mass coefficient models (docs/model.md §3).

Coefficients are normalised as in the paper: k_ii = a_ii / (rho Vol) (i = 1..3) with
Vol = pi D^3 / 12, and k55 = a55 / I_f with I_f = pi rho D^2 Vol / 16.

* :class:`ConstantApparentMass` -- fixed k11, k33, k55. Presets: ``paper`` (k11 = 1.3, k33 = 2.0,
  the constant case of Yavuz's Fig. 4) and ``potential_flow`` (thin hemispherical shell about its
  centre of curvature: k11 = 0.81, k33 = 2.14, k55 = 0; docs/model.md §3.2, vortex-ring panel
  computation; RocketPy's 1.068 rho (4/3) pi R^3 is the same k33).
* :class:`TableApparentMass` -- k11 and k33 tabulated over the acceleration modulus
  |delta| = |dV/dt| D / V^2 and |alpha| (the form of the paper's Fig. 2a from Yavuz & Cockrell).
  No numeric table of Fig. 2a is public; the shipped table is illustrative (see its file).

With a table the coefficients depend on the accelerations they help to determine; the loop is
solved at every evaluation in :mod:`parachute_ros.core.model.dynamics` to ``tolerance`` within
``max_iterations``, and non-convergence raises :class:`~.errors.ConvergenceError`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from parachute_ros.core.errors import ConfigError
from parachute_ros.core.model.tables import GridTable2D, evaluate_patches
from parachute_ros.core.paths import resolve
from parachute_ros.core.validate import Section, read_yaml

CONSTANT_PRESETS: dict[str, tuple[float, float, float]] = {
    "paper": (1.3, 2.0, 0.0),
    "potential_flow": (0.81, 2.14, 0.0),
}


@dataclass(frozen=True)
class ConstantApparentMass:
    k11: float
    k33: float
    k55: float
    label: str = "constant"
    variable: bool = False
    tolerance: float = 1e-10
    max_iterations: int = 1

    def reference_coefficients(self) -> tuple[float, float, float]:
        return self.k11, self.k33, self.k55

    def coefficients(
        self, delta: ArrayLike, alpha: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        shape = np.broadcast(np.asarray(delta), np.asarray(alpha)).shape
        return np.full(shape, self.k11), np.full(shape, self.k33)


@dataclass(frozen=True)
class TableApparentMass:
    k11_table: GridTable2D  # over (|delta|, |alpha| rad)
    k33_table: GridTable2D
    k55: float
    label: str
    tolerance: float
    max_iterations: int
    variable: bool = True
    _both: NDArray[np.float64] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        a, b = self.k11_table, self.k33_table
        if not (np.array_equal(a.x, b.x) and np.array_equal(a.y, b.y)):
            raise ConfigError(f"{self.label}: the k11 and k33 tables must share one (delta, alpha) grid")
        # both surfaces per cell, so that one lookup serves k11 and k33
        object.__setattr__(self, "_both", np.ascontiguousarray(
            np.stack([a.patches, b.patches], axis=2).reshape(-1, 2, 4, 4)))

    def reference_coefficients(self) -> tuple[float, float, float]:
        """Coefficients in steady descent (delta = 0, alpha = 0)."""
        return float(self.k11_table(0.0, 0.0)), float(self.k33_table(0.0, 0.0)), self.k55

    def coefficients(
        self, delta: ArrayLike, alpha: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        d = np.abs(np.asarray(delta, dtype=float))
        a = np.abs(np.asarray(alpha, dtype=float))
        cell, tx, ty = self.k11_table.locate(d, a)
        k = evaluate_patches(self._both, cell, tx, ty)
        return k[..., 0], k[..., 1]


ApparentMassModel = ConstantApparentMass | TableApparentMass


def load_table(path: Path, *, k55: float, tolerance: float, max_iterations: int) -> TableApparentMass:
    """Read a k(delta, alpha) table file (YAML: ``delta``, ``alpha_deg``, ``k11``, ``k33`` grids)."""

    doc = Section(read_yaml(path), str(path))
    doc.string("source", "")
    doc.string("description", "")
    try:
        delta = np.asarray(doc.raw("delta"), dtype=float)
        alpha = np.radians(np.asarray(doc.raw("alpha_deg"), dtype=float))
        k11 = np.asarray(doc.raw("k11"), dtype=float)
        k33 = np.asarray(doc.raw("k33"), dtype=float)
    except (TypeError, ValueError) as err:
        raise ConfigError(f"{path}: delta, alpha_deg, k11 and k33 must be numeric arrays") from err
    doc.finish()
    for name, grid in (("k11", k11), ("k33", k33)):
        if grid.ndim == 2 and np.any(grid < 0):
            raise ConfigError(f"{path}: {name} must be >= 0, got {grid.min()!r}")
    return TableApparentMass(
        k11_table=GridTable2D(delta, alpha, k11, name=f"{path.name}:k11"),
        k33_table=GridTable2D(delta, alpha, k33, name=f"{path.name}:k33"),
        k55=k55, label=f"table:{path.stem}", tolerance=tolerance, max_iterations=max_iterations,
    )


def apparent_mass_from_config(sec: Section, base_dir: Path) -> ApparentMassModel:
    """Build the model from the ``apparent_mass`` section of a system file."""
    model = sec.string("model", "constant", choices=("constant", "table"))
    tol = sec.number("tolerance", 1e-9, minimum=0.0, exclusive=True, maximum=1e-2)
    max_it = sec.integer("max_iterations", 100, minimum=1)
    k55 = sec.number("k55", 0.0, minimum=0.0)
    if model == "constant":
        preset = sec.string("preset", "paper", choices=tuple(CONSTANT_PRESETS))
        d11, d33, _ = CONSTANT_PRESETS[preset]
        out: ApparentMassModel = ConstantApparentMass(
            k11=sec.number("k11", d11, minimum=0.0),
            k33=sec.number("k33", d33, minimum=0.0),
            k55=k55,
            label=preset if not (sec.has("k11") or sec.has("k33")) else "constant",
        )
        sec.raw("table", None)
    else:
        name = sec.string("table", "illustrative_hemispherical")
        p = Path(name)
        path = (base_dir / p) if (not p.is_absolute() and (base_dir / p).is_file()) else resolve(name, "apparent_mass")
        for k in ("preset", "k11", "k33"):
            if sec.has(k):
                raise ConfigError(f"{sec.key(k)}: not used with model 'table' (got {sec.raw(k)!r})")
            sec.raw(k, None)
        out = load_table(path, k55=k55, tolerance=tol, max_iterations=max_it)
    sec.finish()
    return out
