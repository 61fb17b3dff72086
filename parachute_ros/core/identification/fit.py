"""The prediction-error fit: start values, a coarse profile in tau, bounded least squares.

1. Start: the nominal system's values, with dCN/dalpha, CT0, k11 and k33 replaced by what the
   filter itself learns with its random-walk states (``log_drag_scale`` scales the canopy
   force, i.e. CN and CT; ``log_k11``, ``log_k33``) over the samples, when the filter carries
   them (:func:`learned_start`).
2. tau: the criterion on a coarse grid (:data:`TAU_GRID`, other parameters at the start); the
   best point starts the fit.
3. Bounded Fisher scoring (:func:`.scoring.minimize`: central-difference Jacobians, steps on
   the Fisher information J' W J, at most ``max_iterations`` Jacobians) on the pseudo-residuals;
   its Jacobian at the solution gives the Fisher information (:mod:`.fisher`). Where it stalls
   far from a minimum (no step decreases J while the predicted decrease exceeds
   :data:`STALL_DECREASE`: the filter resets, or tau crosses MIN_TAU_S, where the criterion has
   a kink), :func:`scipy.optimize.least_squares` (trust region, forward differences) from the
   start and scoring from its result; the better of the two. (Measured on a 40 s cruciform 4:1
   drop: J is far from quadratic on the scale of the difference step, and the trust region alone stopped where the
   forward-difference gradient vanishes, displaced along the weakly determined direction, a
   common scale of dCN/dalpha, k11 and k33, by several of its sigmas; see :mod:`.scoring`.)
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares

from parachute_ros.core.estimation.config import EstimatorConfig
from parachute_ros.core.evaluation.offline import run_offline
from parachute_ros.core.identification.fisher import FisherResult, analyze_information, block_scores, information
from parachute_ros.core.identification.likelihood import Criterion
from parachute_ros.core.identification.parameters import (
    coordinate_bounds,
    from_coordinates,
    nominal_values,
    to_coordinates,
)
from parachute_ros.core.identification.pool import SERIAL, Workers
from parachute_ros.core.identification.scoring import difference_jacobian, difference_points, minimize
from parachute_ros.core.model.system import System
from parachute_ros.core.sensors.series import SampleSeries

Array = NDArray[np.float64]
TAU_GRID = (0.0, 0.15, 0.3, 0.45, 0.6)  # s
DIFF_STEP = 1e-3  # relative finite-difference step of the optimiser coordinates
START_RANGE = (0.7, 1.4)  # learned factors used as start values
#: scale-factor errors (fraction, 1 sigma) of the IMU taken as consider terms: the ICM-42688-P
#: data-sheet tolerance of +-0.5 % for both (config/sensors/icm42688p.yaml; the filter's
#: gyro.scale_error_std is the same value)
CONSIDER = {"gyro": 0.005, "accel": 0.005}
#: predicted decrease of J above which a scoring that found no decreasing step has stalled
STALL_DECREASE = 1.0
BLOCK_S = 4.0  # s, blocks of the score sums of the sandwich covariance (fisher.block_scores)


@dataclass
class FitResult:
    names: tuple[str, ...]
    start: dict[str, float]
    values: dict[str, float]
    cost: float  # J = sum NIS / 2 at the estimate
    nis_sum: float
    dimensions: int  # sum of the measurement dimensions in J
    fisher: FisherResult
    tau_profile: list[tuple[float, float]]  # (tau s, J) of the coarse start profile
    evaluations: int
    counts: dict[str, int]
    optimizer: dict[str, Any] = field(default_factory=dict)
    #: unmodelled sensor errors: {sensor: {std, shift: {parameter: d theta per unit error}}}
    consider: dict[str, Any] = field(default_factory=dict)


def learned_start(system: System, cfg: EstimatorConfig, series: Sequence[SampleSeries]
                  ) -> dict[str, float]:
    """Nominal values with the filter's own learned factors applied: CT0 times the final
    drag scale (``log_drag_scale`` scales the canopy force), k11 and k33 times theirs (mean of the
    final values over the series), each only when it lies within :data:`START_RANGE` (a
    learned factor beyond is the random walk soaking up another model error, not a start).

    ``cfg`` is the filter's ordinary configuration (gating on): its constant apparent mass is
    set to the system's coefficients and the learned states are switched on."""
    nom = nominal_values(system)
    k11, k33, _ = system.apparent_mass.reference_coefficients()
    learn = cfg.with_updates({"model.apparent_mass": "constant", "model.k11": k11, "model.k33": k33,
                              "model.estimate_drag_scale": True, "model.estimate_apparent_mass": True,
                              "model.vertical_wind": False})  # a wind state would share the drag
    logs: dict[str, list[float]] = {"log_drag_scale": [], "log_k11": [], "log_k33": []}
    for s in series:
        res = run_offline(s, system, learn)
        for k in logs:
            col = res.columns.get(k)
            if col is not None and col.size and math.isfinite(float(col[-1])):
                logs[k].append(float(col[-1]))
    out = dict(nom)
    for name, key in (("ct0", "log_drag_scale"), ("k11", "log_k11"), ("k33", "log_k33")):
        if logs[key]:
            f = math.exp(float(np.mean(logs[key])))
            if START_RANGE[0] <= f <= START_RANGE[1]:
                out[name] *= f
    return out


def fit(crit: Criterion, start: Mapping[str, float], *, tau_grid: Sequence[float] = TAU_GRID,
        max_iterations: int = 20, block_s: float = BLOCK_S,
        consider: Mapping[str, float] | None = None,
        progress: Callable[[str], None] | None = None, workers: Workers = SERIAL) -> FitResult:
    """The fit of the module docstring; the independent filter runs (tau profile, Jacobians,
    consider Jacobians) on ``workers`` (:mod:`.pool`: the result does not depend on them)."""
    names = crit.names
    consider = CONSIDER if consider is None else consider
    fixed = {k: v for k, v in start.items() if k not in names}
    values0 = dict(start)

    def full(theta: Array) -> dict[str, float]:
        return {**fixed, **from_coordinates(names, theta)}

    def profile_point(tau: float) -> tuple[float, float]:
        e, _, _ = crit.residuals({**values0, "tau": tau})
        if progress:
            progress(f"tau profile {tau:.2f} s")
        return float(tau), 0.5 * float(e @ e)

    profile: list[tuple[float, float]] = []
    if "tau" in names and tau_grid:  # the first point alone: it fixes the criterion's measurements
        profile = [profile_point(tau_grid[0]), *workers.map(profile_point, list(tau_grid[1:]))]
        values0["tau"] = min(profile, key=lambda p: p[1])[0]
    theta0 = to_coordinates(names, values0)
    lo, hi = coordinate_bounds(names)
    theta0 = np.clip(theta0, lo + 1e-9, hi - 1e-9)

    def fun(theta: Array) -> tuple[Array, Array]:
        e, w, _ = crit.residuals(full(theta))
        if progress:
            progress("fit")
        return e, w

    sol = minimize(fun, theta0, lo, hi, step=DIFF_STEP, max_iterations=max_iterations, workers=workers)
    trust: dict[str, Any] = {}
    if sol.status == "no decrease" and sol.history and sol.history[-1][1] > STALL_DECREASE:
        # stalled far from a minimum (where the filter resets or tau crosses MIN_TAU_S the
        # gradient misleads): a trust region with forward differences from the start, then
        # scoring from its result; the better of the two
        near = least_squares(lambda th: fun(th)[0], theta0, bounds=(lo, hi), method="trf",
                             diff_step=DIFF_STEP, x_scale="jac", max_nfev=15, xtol=1e-3, ftol=1e-4)
        again = minimize(fun, np.asarray(near.x), lo, hi, step=DIFF_STEP, max_iterations=max_iterations // 2,
                         workers=workers)
        trust = {"status": int(near.status), "nfev": int(near.nfev), "cost": float(near.cost),
                 "cost_before": 0.5 * float(sol.fun @ sol.fun)}
        if again.fun @ again.fun < sol.fun @ sol.fun:
            again.evaluations += sol.evaluations + int(near.nfev)
            sol = again
    values = full(sol.x)
    e = np.asarray(sol.fun)
    nis_sum = float(e @ e)
    w = sol.weights
    dims = int(np.sum(w))  # 2 per accelerometer pair, 1 otherwise
    F = information(np.asarray(sol.jac), w)
    scale = max(1.0, nis_sum / dims)
    B = block_scores(np.asarray(sol.jac), e, crit.times, block_s)
    shifts = consider_shifts(crit, values, np.asarray(sol.jac), e, consider, weights=w, bounds=(lo, hi),
                             workers=workers)
    fisher = analyze_information(names, F, values, scale=scale, scores=B,
                                 consider=[d for d, _ in shifts.values()])
    return FitResult(names=names, start=dict(start), values={n: values[n] for n in names},
                     cost=0.5 * nis_sum, nis_sum=nis_sum, dimensions=dims, fisher=fisher,
                     tau_profile=profile, evaluations=crit.evaluations, counts=crit.counts(),
                     optimizer={"trust_region": trust, "status": sol.status, "iterations": sol.iterations,
                                "evaluations": sol.evaluations,
                                "history": [list(h) for h in sol.history]},
                     consider={k: {"std": sd, "shift": dict(zip(names, (d / sd).tolist(), strict=True))}
                               for k, (d, sd) in shifts.items()})


def scaled_series(series: SampleSeries, sensor: str, factor: float) -> SampleSeries:
    """``series`` with the IMU's specific force (``accel``) or rate (``gyro``) times ``factor``."""
    imu = series.imu
    imu = replace(imu, **{sensor: getattr(imu, sensor) * factor})
    return replace(series, imu=imu)


def consider_shifts(crit: Criterion, values: Mapping[str, float], jac: Array, e: Array,
                    consider: Mapping[str, float], *, weights: Array | None = None,
                    bounds: tuple[Array, Array] | None = None,
                    workers: Workers = SERIAL) -> dict[str, tuple[Array, float]]:
    """Per unmodelled sensor error (``consider``: {"gyro" | "accel": std of the scale-factor
    error, a fraction}) the shift of the estimate (optimiser coordinates) that one std of it
    causes: d theta = -F^-1 (g(sd) - g(0)), g = J' e the gradient of J at the estimate on the
    data scaled by 1 + sd (its Jacobian by central differences) and on the data as they are, F =
    J' W J; coordinates on a bound (``bounds``) stay. The change of the Jacobian with the scale
    is part of it: without it (d theta = -(J'J)^-1 J' de, the change of the residuals only) the
    shifts came out 2.2-2.6 times smaller than those of a re-fit on the scaled data (cruciform
    4:1, 60 s, tau 0, seed 2: gyro -0.87 against -1.92 in ln dCN/dalpha; with the Jacobian's
    change -1.64). The scale factors are one draw per drop that no innovation reveals; their
    shifts enter the covariance as consider terms (:func:`.fisher.analyze_information`). The
    filter runs of all sensors go to ``workers`` at once."""
    out: dict[str, tuple[Array, float]] = {}
    w = np.ones(e.size) if weights is None else weights
    F = jac.T @ (jac * w[:, None])
    names = crit.names
    theta = to_coordinates(names, values)
    lo, hi = bounds if bounds is not None else coordinate_bounds(names)
    free = np.flatnonzero((theta > lo) & (theta < hi))
    if not consider or free.size == 0 or np.linalg.matrix_rank(F[np.ix_(free, free)]) < free.size:
        return out
    fixed = {k: v for k, v in values.items() if k not in names}
    g0 = jac.T @ e
    points, signs = difference_points(theta, lo, hi, DIFF_STEP)
    crits = {sensor: crit.with_series([scaled_series(s, sensor, 1.0 + sd) for s in crit.series])
             for sensor, sd in consider.items() if sd > 0.0}
    tasks = [(c, th) for c in crits.values() for th in (theta, *points)]

    def run(task: tuple[Criterion, Array]) -> Array:
        c, th = task
        return c.residuals({**fixed, **from_coordinates(names, th)})[0]

    done = workers.map(run, tasks)
    for k, (sensor, c) in enumerate(crits.items()):
        r = done[k * (1 + len(points)):(k + 1) * (1 + len(points))]
        es, js = r[0], difference_jacobian(r[1:], r[0], signs, DIFF_STEP)
        crit.evaluations += c.evaluations
        d = np.zeros(theta.size)
        d[free] = -np.linalg.solve(F[np.ix_(free, free)], (js.T @ es - g0)[free])
        out[sensor] = (d, float(consider[sensor]))
    return out
