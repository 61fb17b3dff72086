"""Identified parameters and the one function that turns their values into a system.

Each parameter has a physical value (SI) and an optimiser coordinate: the natural logarithm for
the positive parameters (dCN/dalpha, CT0, k11, k33), the value itself for tau and z_c. The
mapping to the model is :func:`system_with` (the single place where the model is touched, so a
3-D model can plug in by supplying another ``SystemBuilder``):

* ``cn_alpha`` (1/rad): dCN/dalpha at alpha = 0; the whole CN table is scaled by
  cn_alpha / cn_alpha(nominal) (its shape is kept);
* ``ct0`` (-): CT(0); the whole CT table is scaled by ct0 / ct0(nominal);
* ``k11``, ``k33`` (-): constant apparent-mass coefficients (a11 = k11 rho Vol, a33 = k33 rho Vol;
  k55 of the nominal system is kept);
* ``tau`` (s): the Polpitye time lag ``time_lag.tau_s``;
* ``z_c`` (m): ``canopy.cp_offset_m``, the centre of pressure below the mouth-plane centre
  (z_a follows it unless the system file sets ``apparent_mass_offset_m``);
* ``force_scale`` (-, a keyword of :func:`system_with`, not an identified parameter): a factor on
  the whole canopy force (CN and CT tables alike), the estimator's exp(log_drag_scale)
  (:mod:`parachute_ros.core.identification.learned`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from parachute_ros.core.errors import ConfigError
from parachute_ros.core.model.system import System, load_system
from parachute_ros.core.model.tables import CoefficientTable


@dataclass(frozen=True)
class ParameterSpec:
    name: str
    unit: str
    log: bool  # optimiser coordinate ln(value) (positive parameter)
    lower: float  # physical bounds
    upper: float
    needs_oscillation: bool  # identifiable only from a pitch oscillation (IMU needed)
    description: str


PARAMETERS: dict[str, ParameterSpec] = {p.name: p for p in (
    ParameterSpec("cn_alpha", "1/rad", True, 0.05, 10.0, True, "dCN/dalpha at alpha = 0"),
    ParameterSpec("ct0", "-", True, 0.05, 3.0, False, "tangential force coefficient CT(0)"),
    ParameterSpec("k11", "-", True, 0.02, 10.0, True, "apparent-mass coefficient k11"),
    ParameterSpec("k33", "-", True, 0.05, 10.0, False, "apparent-mass coefficient k33"),
    ParameterSpec("tau", "s", False, 0.0, 1.5, True, "Polpitye time lag"),
    ParameterSpec("z_c", "m", False, -5.0, 5.0, True, "centre of pressure below the mouth plane"),
)}
DEFAULT_PARAMETERS = ("cn_alpha", "ct0", "k11", "k33", "tau")
# a lag below this is modelled as none: the filter's Pade states (poles of modulus 2/tau, second
# order 3.46/tau) are stiff for its 0.01 s Runge-Kutta substeps (stable down to 0.0072 s with
# the first order, 0.0122 s with the second; kernel.LAG_STEP_LIMIT), inaccurate before that
MIN_TAU_S = 0.02

SystemBuilder = Callable[[System, Mapping[str, float]], System]


def parse_parameters(text: str | Sequence[str]) -> tuple[str, ...]:
    """Names from ``"cn_alpha,ct0"`` or a list; unknown or repeated names are refused."""
    names = [n.strip() for n in (text.split(",") if isinstance(text, str) else text) if n.strip()]
    if not names:
        raise ConfigError("--params: no parameter named; choose from " + ", ".join(PARAMETERS))
    for n in names:
        if n not in PARAMETERS:
            raise ConfigError(f"--params: unknown parameter {n!r}; choose from " + ", ".join(PARAMETERS))
    if len(set(names)) != len(names):
        raise ConfigError(f"--params: a parameter is named twice in {','.join(names)!r}")
    return tuple(names)


def nominal_values(system: System) -> dict[str, float]:
    """The physical values of every parameter in ``system``."""
    k11, k33, _ = system.apparent_mass.reference_coefficients()
    return {"cn_alpha": float(system.canopy.cn.derivative(0.0)), "ct0": float(system.canopy.ct(0.0)),
            "k11": float(k11), "k33": float(k33), "tau": float(system.time_lag_s),
            "z_c": float(system.canopy.cp_offset_m)}


def overrides(system: System, values: Mapping[str, float], *, force_scale: float = 1.0
              ) -> dict[str, Any]:
    """Dotted system-file overrides (``load_system(..., overrides=...)``) setting ``values``;
    ``force_scale`` (-) multiplies the whole canopy force on top (CN and CT tables alike)."""
    if not (math.isfinite(force_scale) and force_scale > 0.0):
        raise ConfigError(f"force_scale: must be a finite factor > 0, got {force_scale!r}")
    nom = nominal_values(system)
    out: dict[str, Any] = {}
    if force_scale != 1.0:
        out["canopy.aero.CN"] = [float(v) * force_scale for v in _half(system.canopy.cn)[1]]
        out["canopy.aero.CT"] = [float(v) * force_scale for v in _half(system.canopy.ct)[1]]
    if "cn_alpha" in values:
        if nom["cn_alpha"] <= 0.0:
            raise ConfigError(f"cn_alpha: the nominal CN table has slope {nom['cn_alpha']!r} at "
                              "alpha = 0; a scale of it cannot be identified")
        s = values["cn_alpha"] / nom["cn_alpha"]
        out["canopy.aero.CN"] = [float(v) * s * force_scale for v in _half(system.canopy.cn)[1]]
    if "ct0" in values:
        s = values["ct0"] / nom["ct0"]
        out["canopy.aero.CT"] = [float(v) * s * force_scale for v in _half(system.canopy.ct)[1]]
    if "k11" in values or "k33" in values:
        k55 = system.apparent_mass.reference_coefficients()[2]
        out["apparent_mass"] = {"model": "constant", "k11": float(values.get("k11", nom["k11"])),
                                "k33": float(values.get("k33", nom["k33"])), "k55": float(k55)}
    if "tau" in values:
        tau = float(values["tau"])
        out["time_lag.tau_s"] = tau if tau >= MIN_TAU_S else 0.0
    if "z_c" in values:
        out["canopy.cp_offset_m"] = float(values["z_c"])
    return out


def system_with(system: System, values: Mapping[str, float], *, force_scale: float = 1.0) -> System:
    """``system`` with the parameters ``values`` (physical units) set and the canopy force
    scaled by ``force_scale`` (-; the estimator's exp(log_drag_scale)); the model evaluation of
    the identification (planar model; a 3-D model supplies its own builder)."""
    raw = dict(system.raw)
    if "canopy.aero.CN" in (ov := overrides(system, values, force_scale=force_scale)) or "canopy.aero.CT" in ov:
        raw["canopy"] = _with_explicit_aero(system)
    return load_system(raw, overrides=ov)


def _with_explicit_aero(system: System) -> dict[str, Any]:
    """The canopy section with its tables written out (so that scaled copies replace them)."""
    canopy = {k: v for k, v in dict(system.raw["canopy"]).items() if k != "aero"}
    preset = canopy.pop("preset", None)
    if preset is not None:  # the preset's own keys are kept through the loaded values
        c = system.canopy
        canopy.setdefault("type", c.type)
        if c.porosity is not None:
            canopy.setdefault("porosity", c.porosity)
        canopy.setdefault("source", c.source)
    x, cn = _half(system.canopy.cn)
    xt, ct = _half(system.canopy.ct)
    if not np.array_equal(x, xt):
        raise ConfigError("canopy.aero: CN and CT tables on different alpha grids cannot be rescaled")
    canopy["aero"] = {"alpha_deg": [float(f"{math.degrees(a):.12g}") for a in x],
                      "CN": [float(v) for v in cn],
                      "CT": [float(v) for v in ct]}
    return canopy


def _half(table: CoefficientTable) -> tuple[np.ndarray, np.ndarray]:
    """Breakpoints alpha >= 0 (rad) and values of a mirrored table (the file's own samples)."""
    keep = table.x >= 0.0
    return table.x[keep], table.y[keep]


def to_coordinates(names: Sequence[str], values: Mapping[str, float]) -> np.ndarray:
    return np.array([math.log(values[n]) if PARAMETERS[n].log else values[n] for n in names])


def from_coordinates(names: Sequence[str], theta: np.ndarray) -> dict[str, float]:
    return {n: float(math.exp(v)) if PARAMETERS[n].log else float(v) for n, v in zip(names, theta, strict=True)}


def coordinate_bounds(names: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    lo = [math.log(PARAMETERS[n].lower) if PARAMETERS[n].log else PARAMETERS[n].lower for n in names]
    hi = [math.log(PARAMETERS[n].upper) if PARAMETERS[n].log else PARAMETERS[n].upper for n in names]
    return np.array(lo), np.array(hi)
