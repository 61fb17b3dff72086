"""Live stability margins of the system with the estimator's learned constants, with their 1 sigma.

The descent filter (``model.estimate_drag_scale``, ``model.estimate_apparent_mass``) carries
random-walk states of constants (:mod:`parachute_ros.core.estimation.state`):

* ``log_drag_scale``: ln of a factor s on the whole canopy force (the dynamic pressure times CN
  and CT), so the system as identified so far has both tables scaled by s (V0 moves by
  s^(-1/2) when the canopy carries the weight, dCN/dalpha by s);
* ``log_k11``, ``log_k33``: k = k_reference exp(log_k) of a constant apparent-mass model, where
  k_reference are the filter's configured coefficients (``model.apparent_mass``: paper 1.3 / 2.0,
  potential_flow 0.81 / 2.14, constant ``model.k11`` / ``model.k33``). The learned system then has
  that constant apparent mass (k55 of the file kept), whatever model the file has.

:func:`learned_margins` builds that system (:func:`~parachute_ros.core.identification.parameters.system_with`
with ``force_scale``, the identification's one model builder), analyses it
(:func:`~parachute_ros.core.stability.margins.analyze`) and propagates the covariance of the
log-scales to the margins by linearisation (central differences of the analysis in the
log-scales, J P J'): :func:`~parachute_ros.core.identification.margins.propagate`, the code of
the identification's margins, which also samples when asked. With every log-scale 0 and the
file's own coefficients as reference (or no apparent-mass state) the system is the file's
itself, so the margins equal the file's exactly. The linearisation is local: where the trim
changes branch within the spread (a11 against a33 decides whether the system trims at
alpha = 0, :mod:`parachute_ros.core.stability.linearize`) the sampled spread is wider.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from parachute_ros.core.errors import ConfigError
from parachute_ros.core.identification.margins import propagate, result_figures
from parachute_ros.core.identification.parameters import system_with
from parachute_ros.core.model.apparent_mass import CONSTANT_PRESETS, ConstantApparentMass
from parachute_ros.core.model.system import System
from parachute_ros.core.stability.margins import StabilityResult, analyze

Array = NDArray[np.float64]

LEARNED_STATES = ("log_drag_scale", "log_k11", "log_k33")
# published name of the physical value exp(log-scale) (drag_scale) or k_reference exp(log_k)
PHYSICAL = {"log_drag_scale": "drag_scale", "log_k11": "k11", "log_k33": "k33"}
SIGMA_FIGURES = ("largest_real_part", "damping_ratio", "cn_alpha", "cn_alpha_margin")
STEP = 1e-3  # half step of the central differences in a log-scale
LOG_LIMIT = 5.0  # |log-scale| beyond this (a factor 150) is refused as no identification


@dataclass(frozen=True)
class LearnedMargins:
    system: System  # the system with the learned constants
    result: StabilityResult  # its analysis
    log_scales: dict[str, float]  # the learned states used, in the order given
    identified: dict[str, tuple[float, float]]  # PHYSICAL name -> (value, 1 sigma by linearisation)
    sigma: dict[str, float]  # SIGMA_FIGURES (and every other figure) -> 1 sigma (NaN: undefined)
    propagation: dict[str, Any]  # the whole :func:`propagate` output (sampled figures when asked)
    covariance: Array  # of log_scales
    k_reference: tuple[float, float]  # (k11, k33) the log_k are relative to

    def to_json_dict(self) -> dict[str, Any]:
        """The analysis's ``to_json_dict()`` with ``learned_constants``: ``states`` {name: log
        value}, ``covariance`` (rows in that order), ``k_reference``, ``identified`` {drag_scale /
        k11 / k33: {value, std}} and ``std`` {figure: 1 sigma}; NaN as None."""
        return {**self.result.to_json_dict(), "learned_constants": {
            "states": dict(self.log_scales), "covariance": self.covariance.tolist(),
            "k_reference": list(self.k_reference),
            "identified": {k: {"value": v, "std": _finite(sd)} for k, (v, sd) in self.identified.items()},
            "std": {k: _finite(v) for k, v in self.sigma.items()}}}


def _finite(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def filter_reference(choice: str, *, k11: float, k33: float) -> tuple[float, float] | None:
    """The (k11, k33) of the estimator's ``model.apparent_mass`` (``k11``, ``k33``: its
    ``model.k11`` / ``model.k33``), None for ``system`` (the file's reference coefficients)."""
    if choice == "system":
        return None
    if choice == "constant":
        return (float(k11), float(k33))
    if choice not in CONSTANT_PRESETS:
        raise ConfigError(f"apparent_mass: got {choice!r}; allowed: "
                          f"{[*CONSTANT_PRESETS, 'constant', 'system']}")
    return CONSTANT_PRESETS[choice][0], CONSTANT_PRESETS[choice][1]


def learned_states(names: Sequence[str], state: ArrayLike, covariance: ArrayLike
                   ) -> tuple[dict[str, float], Array]:
    """The learned log-scales of a filter state and their covariance block.

    ``names``: the state names (n), ``state``: n values, ``covariance``: n x n row-major (n*n
    values) or an n x n array. Returns ({}, 0 x 0) when the state carries none. Raises
    :class:`ConfigError` naming the field on a size mismatch, a non-finite or absurd (beyond
    :data:`LOG_LIMIT`) log-scale or a malformed covariance block (:func:`check_covariance`)."""
    names = list(names)
    x = np.asarray(state, dtype=float).ravel()
    p = np.asarray(covariance, dtype=float).ravel()
    n = len(names)
    if x.size != n:
        raise ConfigError(f"state: {x.size} values for {n} state_names")
    if p.size != n * n:
        raise ConfigError(f"covariance: {p.size} values for {n} state_names (need {n * n})")
    idx = [names.index(k) for k in LEARNED_STATES if k in names]
    if not idx:
        return {}, np.zeros((0, 0))
    block = p.reshape(n, n)[np.ix_(idx, idx)]
    scales = {names[i]: float(x[i]) for i in idx}
    for k, v in scales.items():
        if not math.isfinite(v):
            raise ConfigError(f"state: {k} is {v!r}")
        if abs(v) > LOG_LIMIT:
            raise ConfigError(f"state: {k} is {v!r}, beyond +-{LOG_LIMIT:g} (a factor "
                              f"{math.exp(LOG_LIMIT):.0f}): not an identification")
    return scales, check_covariance(block, list(scales))


def check_covariance(cov: ArrayLike, names: Sequence[str]) -> Array:
    """``cov`` as a symmetric n x n array with a non-negative diagonal, or a ConfigError."""
    c = np.asarray(cov, dtype=float)
    n = len(names)
    if c.shape != (n, n):
        raise ConfigError(f"covariance: shape {c.shape} for the {n} log-scales {list(names)}")
    if not np.all(np.isfinite(c)):
        raise ConfigError(f"covariance: non-finite values for {list(names)}")
    d = np.diag(c)
    if np.any(d < 0.0):
        k = names[int(np.argmin(d))]
        raise ConfigError(f"covariance: variance of {k} is {float(np.min(d))!r} (< 0)")
    scale = np.sqrt(np.outer(d, d)) + 1e-300
    if np.any(np.abs(c - c.T) > 1e-6 * scale + 1e-15):
        raise ConfigError(f"covariance: not symmetric for {list(names)}")
    out: Array = 0.5 * (c + c.T)
    return out


def learned_system(system: System, log_scales: Mapping[str, float], *,
                   k_reference: tuple[float, float] | None = None) -> System:
    """``system`` with the learned constants: canopy force times exp(log_drag_scale), constant
    apparent mass k_reference exp(log_k11 / log_k33) when either state is given.

    ``k_reference``: (k11, k33) the filter's log_k are relative to; None: the file's reference
    coefficients (:meth:`reference_coefficients`). Unchanged (the same object) when nothing
    changes: no drag state or log_drag_scale 0, and no apparent-mass state or the file's own
    constant coefficients."""
    for k, v in log_scales.items():
        if k not in LEARNED_STATES:
            raise ConfigError(f"log_scales: unknown state {k!r}; learned states are {list(LEARNED_STATES)}")
        if not (math.isfinite(v) and abs(v) <= LOG_LIMIT):
            raise ConfigError(f"log_scales: {k} must be finite and within +-{LOG_LIMIT:g}, got {v!r}")
    scale = math.exp(log_scales.get("log_drag_scale", 0.0))
    values: dict[str, float] = {}
    if "log_k11" in log_scales or "log_k33" in log_scales:
        ref = k_reference if k_reference is not None else system.apparent_mass.reference_coefficients()[:2]
        k11 = float(ref[0]) * math.exp(log_scales.get("log_k11", 0.0))
        k33 = float(ref[1]) * math.exp(log_scales.get("log_k33", 0.0))
        am = system.apparent_mass
        if not (isinstance(am, ConstantApparentMass) and (am.k11, am.k33) == (k11, k33)):
            values = {"k11": k11, "k33": k33}
    if not values and scale == 1.0:
        return system
    return system_with(system, values, force_scale=scale)


def learned_margins(system: System, log_scales: Mapping[str, float], covariance: ArrayLike, *,
                    altitude_m: float, pade_order: int = 3,
                    k_reference: tuple[float, float] | None = None,
                    samples: int = 0, seed: int = 0) -> LearnedMargins:
    """Margins of :func:`learned_system` at ``altitude_m`` (m MSL) and their 1 sigma.

    ``covariance``: of the log-scales, in the order of ``log_scales``. The sigma of each figure
    is sqrt(g' P g), g by central differences (half step :data:`STEP`) of the analysis in the
    log-scales; ``samples`` > 0 also draws the log-scales from N(x, P) (``propagation``)."""
    names = [k for k in log_scales]
    cov = check_covariance(covariance, names)
    x = np.array([float(log_scales[k]) for k in names])
    learned = learned_system(system, log_scales, k_reference=k_reference)
    result = analyze(learned, altitude_m=altitude_m, pade_order=pade_order)

    def at(th: Array) -> dict[str, float]:
        s = learned_system(system, dict(zip(names, (float(v) for v in th), strict=True)),
                           k_reference=k_reference)
        return result_figures(analyze(s, altitude_m=altitude_m, pade_order=pade_order))

    prop = propagate(at, x, cov, np.full(len(names), STEP), base=result_figures(result),
                     samples=samples, seed=seed)
    sigma = {k: float(v["std_linearized"]) for k, v in prop.items() if isinstance(v, dict)}
    ref = k_reference if k_reference is not None else system.apparent_mass.reference_coefficients()[:2]
    base = {"log_drag_scale": 1.0, "log_k11": float(ref[0]), "log_k33": float(ref[1])}
    identified = {}
    for i, k in enumerate(names):
        value = base[k] * math.exp(x[i])
        identified[PHYSICAL[k]] = (value, value * math.sqrt(cov[i, i]))
    return LearnedMargins(learned, result, dict(zip(names, (float(v) for v in x), strict=True)),
                          identified, sigma, prop, cov, (float(ref[0]), float(ref[1])))
