"""Time-domain simulation of the descent (docs/model.md §2-§4, §6).

State vector ``y = [x_E, h, theta, u, w, q]``: horizontal position (m), altitude of the origin O
(m above MSL), pitch (rad), body velocities of O (m/s) and pitch rate (rad/s).

Integration is adaptive DOP853 driven step by step (:mod:`.engines`), so that

* the Polpitye time lag (a delay equation) can read the canopy-point velocity at t - tau from the
  dense output of already accepted steps (method of steps: the step size is capped at tau, so
  every stage's t - tau lies in the accepted history; before t0 the history is the initial state);
* ground impact (h = 0 at the origin O, or ``ground_altitude_m``) ends the run at the root of the
  dense output; with ``stop_beyond_tables`` so does the canopy angle of attack reaching the end
  of the CN/CT tables (a tumbling system, outside the model's range);
* a failed step, or a run that needs more than ``max_rhs_evaluations`` right-hand-side
  evaluations (collapsed steps), raises :class:`~.errors.SolverError` (never a silent partial
  result).

With tau = 0 no history is used at all, so the lag model reproduces the lag-free model exactly.

Two engines integrate the same equations with the same algorithm: ``"numpy"`` drives SciPy's
DOP853 with :func:`.dynamics.accelerations` in Python; ``"compiled"`` runs the transcription of
DOP853 in :mod:`.dop853` with the scalar kernel of :mod:`.fastpath`, compiled by numba (the
``fast`` extra), about two orders of magnitude faster. ``"auto"`` (default) takes the compiled
engine when numba is available. Both agree within the integration tolerance (tests).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core import jit
from parachute_ros.core.errors import ConfigError, ParachuteError, SolverError
from parachute_ros.core.model import fastpath
from parachute_ros.core.model.dynamics import Accelerations, ModelParams, accelerations, kinematics
from parachute_ros.core.model.system import Derived, System
from parachute_ros.core.simulation.engines import Setup, integrate_compiled, integrate_scipy

Array = NDArray[np.float64]
ENGINES = ("auto", "compiled", "numpy")
COLUMNS = ("t", "x_e", "altitude", "theta", "alpha", "u", "w", "q", "speed", "descent_rate",
           "k11", "k33", "delta", "u_dot", "w_dot", "q_dot")


@dataclass(frozen=True, kw_only=True)
class SimulationOptions:
    duration_s: float = 60.0  # s
    altitude_m: float = 1000.0  # initial altitude of O, m MSL
    initial_pitch_deg: float = 10.0  # deg, axis tilt from the vertical at release
    initial_speed_mps: float | None = None  # m/s, vertical descent speed at release (default V0)
    initial_state: tuple[float, ...] | None = None  # full [x_E, h, theta, u, w, q] instead
    output_dt_s: float = 0.01  # s, spacing of the returned samples
    rtol: float = 1e-7
    atol: float = 1e-8
    max_step_s: float = 0.05  # s
    ground_altitude_m: float | None = 0.0  # None: do not stop at the ground
    time_lag_s: float | None = None  # overrides the system's tau when given
    engine: str = "auto"  # "auto", "compiled" (numba) or "numpy" (SciPy DOP853, reference)
    stop_beyond_tables: bool = False  # end the run when |alpha| leaves the CN/CT tables
    max_rhs_evaluations: int | None = None  # give up beyond (default 20000 per s + 200000)

    def validate(self) -> None:
        checks = [("duration_s", self.duration_s, 0.0), ("output_dt_s", self.output_dt_s, 0.0),
                  ("rtol", self.rtol, 0.0), ("atol", self.atol, 0.0), ("max_step_s", self.max_step_s, 0.0)]
        for name, value, lo in checks:
            if not math.isfinite(value) or value <= lo:
                raise ConfigError(f"simulation.{name}: must be a finite number > {lo:g}, got {value!r}")
        if not math.isfinite(self.initial_pitch_deg) or abs(self.initial_pitch_deg) >= 90.0:
            raise ConfigError(
                f"simulation.initial_pitch_deg: must be within (-90, 90), got {self.initial_pitch_deg!r}"
            )
        if self.time_lag_s is not None and not (0.0 <= self.time_lag_s <= 5.0):
            raise ConfigError(f"simulation.time_lag_s: must be within [0, 5] s, got {self.time_lag_s!r}")
        if self.max_rhs_evaluations is not None and self.max_rhs_evaluations < 100:
            raise ConfigError(
                f"simulation.max_rhs_evaluations: must be >= 100, got {self.max_rhs_evaluations!r}")
        if self.engine not in ENGINES:
            raise ConfigError(f"simulation.engine: must be one of {list(ENGINES)}, got {self.engine!r}")
        if self.engine == "compiled" and not jit.AVAILABLE:
            raise ConfigError("simulation.engine: 'compiled' needs numba (the 'fast' extra), which "
                              "is not installed or disabled by PARACHUTE_ROS_NUMBA=0")

    @property
    def resolved_engine(self) -> str:
        """The engine a run uses: "compiled" or "numpy"."""
        if self.engine == "auto":
            return "compiled" if jit.AVAILABLE else "numpy"
        return self.engine


@dataclass
class SimulationResult:
    columns: dict[str, Array]
    derived: Derived
    system: System
    options: SimulationOptions
    hit_ground: bool
    rhs_evaluations: int = 0
    notes: list[str] = field(default_factory=list)
    engine: str = "numpy"  # engine that produced the run
    tumbled: bool = False  # stopped because |alpha| left the tables (stop_beyond_tables)

    def __getitem__(self, name: str) -> Array:
        return self.columns[name]

    @property
    def t(self) -> Array:
        return self.columns["t"]


def initial_state(system: System, opts: SimulationOptions, derived: Derived) -> Array:
    """Release state: vertical descent at ``initial_speed_mps`` (default V0), axis tilted."""
    if opts.initial_state is not None:
        y0 = np.asarray(opts.initial_state, dtype=float)
        if y0.shape != (6,) or not np.all(np.isfinite(y0)):
            raise ConfigError(f"simulation.initial_state: expected 6 finite numbers, got {opts.initial_state!r}")
        return y0
    v = derived.V0 if opts.initial_speed_mps is None else opts.initial_speed_mps
    th = math.radians(opts.initial_pitch_deg)
    return np.array([0.0, opts.altitude_m, th, -v * math.sin(th), v * math.cos(th), 0.0])


def simulate(system: System, options: SimulationOptions | None = None, *,
             gravity: bool = True, aero: bool = True) -> SimulationResult:
    """Integrate the descent. ``gravity``/``aero`` switch force groups off (for energy checks)."""
    opts = options or SimulationOptions()
    opts.validate()
    derived = system.derived(altitude_m=opts.altitude_m)
    p = ModelParams.from_system(system, gravity=gravity, aero=aero)
    tau = system.time_lag_s if opts.time_lag_s is None else opts.time_lag_s
    y0 = initial_state(system, opts, derived)
    if opts.ground_altitude_m is not None and y0[1] <= opts.ground_altitude_m:
        raise ConfigError(
            f"simulation.altitude_m: start altitude {y0[1]:g} m is at or below the ground "
            f"({opts.ground_altitude_m:g} m)"
        )
    max_evals = opts.max_rhs_evaluations
    if max_evals is None:
        max_evals = int(20000 * opts.duration_s) + 200000
    setup = Setup(
        name=system.name, y0=y0, t_end=opts.duration_s, rtol=opts.rtol, atol=opts.atol,
        max_step=opts.max_step_s if tau <= 0.0 else min(opts.max_step_s, tau), tau=tau,
        ground=opts.ground_altitude_m,
        alpha_max=float(p.cn.x[-1]) if opts.stop_beyond_tables else math.inf, max_evals=max_evals,
    )
    engine = opts.resolved_engine
    out = (integrate_compiled if engine == "compiled" else integrate_scipy)(p, setup)
    t0, t_end = 0.0, out.t_end
    n = math.floor((t_end - t0) / opts.output_dt_s + 1e-9) + 1
    ts = np.asarray(t0 + opts.output_dt_s * np.arange(n), dtype=np.float64)
    if out.stop and ts[-1] < t_end:
        ts = np.append(ts, t_end)
    ys = out.sample(ts)
    try:
        cols = _columns(p, ts, ys, tau, out.sample, compiled=engine == "compiled")
    except SolverError:
        raise
    except ParachuteError as err:
        raise SolverError(f"simulation of {system.name!r} failed: {err}") from err
    result = SimulationResult(cols, derived, system, opts, out.stop == "ground",
                              rhs_evaluations=out.evaluations, engine=engine,
                              tumbled=out.stop == "tumbled")
    if out.stop == "ground":
        result.notes.append(f"ground impact at t = {t_end:.3f} s")
    if out.stop == "tumbled":
        result.notes.append(
            f"stopped at t = {t_end:.3f} s: the canopy angle of attack reached the end of the "
            f"aerodynamic tables (|alpha| = {math.degrees(setup.alpha_max):.0f} deg), the system "
            "tumbled")
    note = _table_range_note(p, cols)
    if note:
        result.notes.append(note)
    return result


def _table_range_note(p: ModelParams, cols: dict[str, Array]) -> str:
    """A note when the canopy angle of attack left the CN/CT tables (held at the end values)."""
    a_max = float(p.cn.x[-1])
    beyond = np.abs(cols["alpha"]) > a_max + 1e-9
    if not np.any(beyond):
        return ""
    i = int(np.argmax(beyond))
    return (f"angle of attack left the aerodynamic tables (|alpha| <= {math.degrees(a_max):.0f} "
            f"deg) at t = {float(cols['t'][i]):.2f} s, reaching "
            f"{math.degrees(float(np.max(np.abs(cols['alpha'])))):.0f} deg: beyond the tables "
            "CN and CT are held at their end values, outside the model's range")


def _columns(p: ModelParams, ts: Array, ys: Array, tau: float,
             sample: Callable[[Array], Array], *, compiled: bool = False) -> dict[str, Array]:
    x_e, h, th, u, w, q = ys.T
    if tau > 0.0:
        yl = sample(ts - tau)
        aero: tuple[Array, Array] | None = (yl[:, 3] + yl[:, 5] * p.z_c, yl[:, 4])
    else:
        aero = None
    fn = fastpath.accelerations if compiled else accelerations
    acc: Accelerations = fn(p, th, u, w, q, h, aero_velocity=aero)
    _, hdot = kinematics(th, u, w)
    return {
        "t": ts, "x_e": x_e, "altitude": h, "theta": th, "alpha": acc.alpha, "u": u, "w": w, "q": q,
        "speed": np.hypot(u, w), "descent_rate": -hdot, "k11": acc.k11, "k33": acc.k33,
        "delta": acc.delta, "u_dot": acc.u_dot, "w_dot": acc.w_dot, "q_dot": acc.q_dot,
    }
