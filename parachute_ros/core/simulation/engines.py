"""The two integration engines of :func:`.simulate.simulate`.

* :func:`integrate_scipy` -- SciPy's adaptive DOP853 stepped in Python with the NumPy
  right-hand side of :func:`.dynamics.accelerations` (the reference engine; no numba needed).
* :func:`integrate_compiled` -- the transcription of the same DOP853 in :mod:`.dop853` with the
  compiled scalar kernel of :mod:`.fastpath`.

Both use the method of steps for the time lag (steps capped at tau, the canopy-point velocity at
t - tau read from the dense output of accepted steps, the initial state before t0), stop after
the first accepted step that ends at the ground or, when asked, with the canopy angle of attack
beyond ``alpha_max`` (the event time is the root on that step's dense output), give up after
``max_evals`` right-hand-side evaluations, and raise :class:`~.errors.SolverError` (or
:class:`~.errors.ConvergenceError`) on any failure, never returning a partial result.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import DOP853, DenseOutput
from scipy.optimize import brentq

from parachute_ros.core.errors import ConvergenceError, ParachuteError, SolverError
from parachute_ros.core.model import fastpath
from parachute_ros.core.model.dynamics import ModelParams, accelerations, kinematics
from parachute_ros.core.model.kernel import ALTITUDE_RANGE, NO_CONVERGENCE, NO_FIXED_POINT, OK, pack
from parachute_ros.core.simulation import dop853

Array = NDArray[np.float64]


@dataclass(frozen=True, kw_only=True)
class Setup:
    """What both engines need (SI units, angles rad)."""

    name: str  # system name, for messages
    y0: Array  # [x_E, h, theta, u, w, q] at t = 0
    t_end: float  # s
    rtol: float
    atol: float
    max_step: float  # s (already capped at tau)
    tau: float  # s
    ground: float | None  # m MSL, None: no ground
    alpha_max: float  # rad, math.inf: no limit
    max_evals: int


@dataclass
class Outcome:
    history: Callable[[float], Array]
    sample: Callable[[Array], Array]  # states at an array of times (rows)
    t_end: float  # s, end of the run (event time if stopped)
    stop: str  # "", "ground" or "tumbled"
    evaluations: int


def state_text(p: ModelParams, y: Array) -> str:
    """theta, canopy angle of attack and w of a state, for error messages."""
    alpha = math.degrees(math.atan2(float(y[3] + y[5] * p.z_c), float(y[4])))
    return (f"theta = {math.degrees(float(y[2])):.1f} deg, alpha = {alpha:.1f} deg, "
            f"w = {float(y[4]):.4g} m/s")


def _stall_message(t: float, n: int, p: ModelParams, y: Array) -> str:
    return (f"integration stalled at t = {t:.4f} s ({state_text(p, y)}): more than {n} "
            "right-hand-side evaluations; the steps collapsed, e.g. chattering at a "
            "discontinuity of the force tables")


def _event_time(f: Callable[[float], float], t_lo: float, t_hi: float) -> float:
    """Root of the event function ``f`` on the step [t_lo, t_hi] that ends past the event."""
    if f(t_lo) * f(t_hi) > 0.0:  # pragma: no cover - the step starts before the event
        return t_lo
    return float(brentq(f, t_lo, t_hi, xtol=1e-9))


def _alpha_excess(p: ModelParams, alpha_max: float) -> Callable[[Array], float]:
    return lambda y: abs(math.atan2(float(y[3] + y[5] * p.z_c), float(y[4]))) - alpha_max


def _event(dense: Callable[[float], Array], stop: str, ground: float | None,
           excess: Callable[[Array], float]) -> Callable[[float], float]:
    """Event function on a step's dense output: altitude above ground, or |alpha| excess."""
    if stop == "ground":
        g = float(ground if ground is not None else 0.0)
        return lambda tt: float(dense(tt)[1]) - g
    return lambda tt: excess(dense(tt))


class _History:
    """Dense output of accepted SciPy steps, queried at t - tau."""

    def __init__(self, t0: float, y0: Array) -> None:
        self.t0 = t0
        self.y0 = y0
        self.ends: list[float] = []
        self.dense: list[DenseOutput] = []

    def append(self, t_hi: float, dense: DenseOutput) -> None:
        self.ends.append(t_hi)
        self.dense.append(dense)

    def __call__(self, t: float) -> Array:
        if t <= self.t0 or not self.ends:
            return self.y0
        i = bisect.bisect_left(self.ends, t)
        if i >= len(self.ends):
            i = len(self.ends) - 1
        return np.asarray(self.dense[i](t))

    def sample(self, ts: Array) -> Array:
        out = np.empty((ts.size, self.y0.size))
        for j, t in enumerate(ts):
            out[j] = self(float(t))
        return out


def integrate_scipy(p: ModelParams, s: Setup) -> Outcome:
    """SciPy's DOP853 stepped in Python with the NumPy right-hand side (the reference)."""
    t0 = 0.0
    history = _History(t0, s.y0)
    state = {"delta": 0.0, "evals": 0}

    def lagged(t: float) -> tuple[float, float] | None:
        if s.tau <= 0.0:
            return None
        yl = history(t - s.tau)
        return float(yl[3] + yl[5] * p.z_c), float(yl[4])

    def rhs(t: float, y: Array) -> Array:
        state["evals"] += 1
        acc = accelerations(p, y[2], y[3], y[4], y[5], y[1], aero_velocity=lagged(t),
                            delta_guess=state["delta"])
        state["delta"] = float(acc.delta)
        xdot, hdot = kinematics(y[2], y[3], y[4])
        return np.array([xdot, hdot, y[5], acc.u_dot, acc.w_dot, acc.q_dot], dtype=float)

    excess = _alpha_excess(p, s.alpha_max)
    t_end, stop = s.t_end, ""
    try:
        solver = DOP853(rhs, t0, s.y0, s.t_end, rtol=s.rtol, atol=s.atol, max_step=s.max_step)
        while solver.status == "running":
            message = solver.step()
            if solver.status == "failed":
                raise SolverError(f"integration failed at t = {solver.t:.4f} s "
                                  f"({state_text(p, solver.y)}): {message}")
            dense = solver.dense_output()
            history.append(solver.t, dense)
            if not np.all(np.isfinite(solver.y)):
                raise SolverError(f"integration produced non-finite state at t = {solver.t:.4f} s")
            ground = s.ground is not None and solver.y[1] <= s.ground
            if ground or excess(solver.y) > 0.0:
                stop = "ground" if ground else "tumbled"
                t_end = _event_time(_event(dense, stop, s.ground, excess), solver.t_old, solver.t)
                break
            if state["evals"] > s.max_evals:
                raise SolverError(_stall_message(solver.t, s.max_evals, p, solver.y))
    except SolverError:
        raise
    except ParachuteError as err:
        raise SolverError(f"simulation of {s.name!r} failed: {err}") from err
    return Outcome(history, history.sample, t_end, stop, int(state["evals"]))


def integrate_compiled(p: ModelParams, s: Setup) -> Outcome:
    """The whole integration in compiled code (:func:`.dop853.integrate`)."""
    t0 = 0.0
    g = float(s.ground) if s.ground is not None else 0.0
    y0 = np.ascontiguousarray(s.y0, dtype=float)
    tol = dop853.Tolerances(s.rtol, s.atol, s.max_step, s.max_evals)
    run = dop853.integrate(pack(p), dop853.TABLEAU, y0, t0, s.t_end, s.tau, tol,
                           dop853.Stops(s.ground is not None, g, s.alpha_max))
    hist = dop853.history(run, t0, y0)

    def history(t: float) -> Array:
        out = np.empty(y0.size)
        dop853.history_eval(hist, t, out)
        return out

    def sample(ts: Array) -> Array:
        return dop853.sample(hist, np.ascontiguousarray(ts, dtype=float))

    status = run.status
    if status in (NO_CONVERGENCE, NO_FIXED_POINT, ALTITUDE_RANGE):
        th, u, w, q, h = (float(run.fail_y[k]) for k in (2, 3, 4, 5, 1))
        msg = fastpath.failure_message(status, th, u, w, q, h, p.z_c, p.am.max_iterations,
                                       p.am.tolerance)
        if status == ALTITUDE_RANGE:
            raise SolverError(f"simulation of {s.name!r} failed: {msg}")
        raise ConvergenceError(msg)
    if status == dop853.STEP_TOO_SMALL:
        raise SolverError(f"integration failed at t = {run.fail_t:.4f} s "
                          f"({state_text(p, run.fail_y)}): Required step size is less than "
                          "spacing between numbers.")
    if status == dop853.NON_FINITE:
        raise SolverError(f"integration produced non-finite state at t = {run.fail_t:.4f} s")
    if status == dop853.STALLED:
        raise SolverError(_stall_message(run.fail_t, s.max_evals, p, run.fail_y))
    if status in (dop853.GROUND, dop853.TUMBLED):
        i = run.n_steps - 1
        buf = np.empty(y0.size)

        def last_step(tt: float) -> Array:
            dop853.dense_eval(run.t_old[i], run.t_new[i], run.y_old[i], run.F[i], tt, buf)
            return buf

        stop = "ground" if status == dop853.GROUND else "tumbled"
        f = _event(last_step, stop, s.ground, _alpha_excess(p, s.alpha_max))
        t_hit = _event_time(f, float(run.t_old[i]), float(run.t_new[i]))
        return Outcome(history, sample, t_hit, stop, run.nfev)
    if status != OK:  # pragma: no cover - every code is handled above
        raise SolverError(f"compiled integration returned unknown status {status}")
    return Outcome(history, sample, s.t_end, "", run.nfev)
