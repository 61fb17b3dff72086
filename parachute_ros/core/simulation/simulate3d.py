"""Time-domain simulation of the axisymmetric 3-D model (docs/model.md §10).

The model is the planar model's (same :class:`~.dynamics.ModelParams`, tables, apparent-mass
loop, density, lag and integrator) in six degrees of freedom: :mod:`.kernel3d` holds the
equations, :mod:`.dop853_3d` the compiled DOP853 with the method of steps. From a planar state
(no roll rate, no out-of-plane velocity, no wind) it reproduces :func:`.simulate.simulate`
(tests/test_model3d.py).

Release state (:func:`initial_state3d`): the air-relative velocity of O is vertical, downwards,
at ``initial_speed_mps`` (default V0), so over the ground the system moves with the wind at t = 0
(steady plus turbulence); the
axis is tilted by ``initial_pitch_deg`` in the x_E-z_E plane (as the planar model) and by
``coning_deg`` out of it (about the east axis, towards north for a positive angle), so the
initial total angle of attack is acos(cos(pitch) cos(coning)); the body spins at
``spin_rate_dps`` about the store's upward axis (S z, counter-clockwise seen from above; the
body rate r about the downward model z is its negative).

Columns: those of :data:`.simulate.COLUMNS` (``theta`` = tilt of the axis from the vertical,
``alpha`` = alpha_t, ``u``/``w``/``q`` and their rates in body axes) then :data:`COLUMNS_3D`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq

from parachute_ros.core.errors import ConfigError, ConvergenceError, SolverError
from parachute_ros.core.model.dynamics import ModelParams
from parachute_ros.core.model.kernel import ALTITUDE_RANGE, NO_CONVERGENCE, NO_FIXED_POINT, OK, pack
from parachute_ros.core.model.kernel3d import CLP, IZZ, N_P3, N_WK, Kernel3D, state_alpha
from parachute_ros.core.model.kinematics import quaternion_from_matrix, rpy_matrix
from parachute_ros.core.model.system import System
from parachute_ros.core.model.wind import WindOptions, WindSeries, wind_series
from parachute_ros.core.simulation import dop853, dop853_3d
from parachute_ros.core.simulation.simulate import COLUMNS, SimulationOptions, SimulationResult

Array = NDArray[np.float64]
COLUMNS_3D = ("north", "v", "p", "r", "v_dot", "p_dot", "r_dot", "orientation_x", "orientation_y",
              "orientation_z", "orientation_w", "roll", "spin_rate", "airspeed", "wind_east",
              "wind_north", "wind_up", "east_velocity", "north_velocity")
ALL_COLUMNS = (*COLUMNS, *COLUMNS_3D)


@dataclass(frozen=True, kw_only=True)
class Options3D:
    """The 3-D part of a run (the rest is :class:`.simulate.SimulationOptions`)."""

    spin_rate_dps: float = 0.0  # deg/s about the store's upward axis at release
    coning_deg: float = 0.0  # deg, tilt out of the plane of the initial pitch
    wind: WindOptions = field(default_factory=WindOptions)
    initial_state: tuple[float, ...] | None = None  # the full 14-element state instead

    def validate(self) -> None:
        if not math.isfinite(self.spin_rate_dps):
            raise ConfigError(f"simulation.spin_rate_dps: must be finite, got {self.spin_rate_dps!r}")
        if not math.isfinite(self.coning_deg) or abs(self.coning_deg) >= 90.0:
            raise ConfigError(f"simulation.coning_deg: must be within (-90, 90), got {self.coning_deg!r}")
        self.wind.validate()


def kernel3d_data(system: System, wind: WindSeries, *, gravity: bool = True,
                  aero: bool = True) -> Kernel3D:
    """The compiled model's parameters: the planar pack plus I_zz, C_lp and the wind."""
    p3 = np.zeros(N_P3)
    p3[IZZ], p3[CLP] = system.izz, system.canopy.roll_damping
    if p3[IZZ] <= 0.0:
        raise ConfigError("canopy.roll_inertia_kg_m2 / store.roll_inertia_kg_m2: the roll inertia of the "
                          f"system must be > 0 for the 3-D model, got {p3[IZZ]!r} kg m^2")
    p = ModelParams.from_system(system, gravity=gravity, aero=aero)
    return Kernel3D(pack(p), p3, wind.steady, wind.x, wind.c)


def planar_to_3d(y6: Array) -> Array:
    """The 3-D state of a planar state [x_E, h, theta, u, w, q]."""
    x, h, th, u, w, q = (float(v) for v in y6)
    return np.array([x, 0.0, h, math.cos(0.5 * th), 0.0, math.sin(0.5 * th), 0.0,
                     u, 0.0, w, 0.0, q, 0.0, 0.0])


def initial_state3d(opts: SimulationOptions, o3: Options3D, v0: float, wind_e: Array) -> Array:
    """Release state (module docstring), or the given 14- or 6-element state."""
    if o3.initial_state is not None:
        y0 = np.asarray(o3.initial_state, dtype=float)
        if y0.shape != (14,) or not np.all(np.isfinite(y0)):
            raise ConfigError(f"simulation.initial_state: expected 14 finite numbers, got {o3.initial_state!r}")
        return y0
    if opts.initial_state is not None:
        y6 = np.asarray(opts.initial_state, dtype=float)
        if y6.shape != (6,) or not np.all(np.isfinite(y6)):
            raise ConfigError(f"simulation.initial_state: expected 6 finite numbers, got {opts.initial_state!r}")
        return planar_to_3d(y6)
    speed = v0 if opts.initial_speed_mps is None else opts.initial_speed_mps
    c0 = rpy_matrix(math.radians(o3.coning_deg), 0.0, 0.0) @ rpy_matrix(0.0, math.radians(opts.initial_pitch_deg), 0.0)
    qx, qy, qz, qw = quaternion_from_matrix(c0)
    v_body = c0.T @ (np.asarray(wind_e, dtype=float) + np.array([0.0, 0.0, speed]))
    r = -math.radians(o3.spin_rate_dps)
    return np.array([0.0, 0.0, opts.altitude_m, qw, qx, qy, qz, *v_body, 0.0, 0.0, r, 0.0])


def simulate3d(system: System, options: SimulationOptions | None = None, o3: Options3D | None = None, *,
               gravity: bool = True, aero: bool = True) -> SimulationResult:
    """Integrate the 3-D descent; the result's columns are :data:`ALL_COLUMNS`."""
    opts = options or SimulationOptions()
    o3 = o3 or Options3D()
    opts.validate()
    o3.validate()
    derived = system.derived(altitude_m=opts.altitude_m)
    wind = wind_series(o3.wind, duration_s=opts.duration_s, airspeed_mps=derived.V0)
    k3 = kernel3d_data(system, wind, gravity=gravity, aero=aero)
    tau = system.time_lag_s if opts.time_lag_s is None else opts.time_lag_s
    y0 = initial_state3d(opts, o3, derived.V0, wind.steady + wind.c[:, 3, 0])  # the wind at t = 0
    ground = opts.ground_altitude_m
    if ground is not None and y0[2] <= ground:
        raise ConfigError(f"simulation.altitude_m: start altitude {y0[2]:g} m is at or below the ground ({ground:g} m)")
    max_evals = opts.max_rhs_evaluations or int(20000 * opts.duration_s) + 200000
    max_step = opts.max_step_s if tau <= 0.0 else min(opts.max_step_s, tau)
    alpha_max = float(system.canopy.cn.x[-1]) if opts.stop_beyond_tables else math.inf
    y0 = np.ascontiguousarray(y0)
    tol = dop853.Tolerances(opts.rtol, opts.atol, max_step, max_evals)
    stops = dop853.Stops(ground is not None, float(ground or 0.0), alpha_max)
    run = dop853_3d.integrate3(k3, dop853.TABLEAU, y0, 0.0, opts.duration_s, tau, tol, stops)
    _raise_for(run, system)
    t_end, stop = opts.duration_s, ""
    if run.status in (dop853.GROUND, dop853.TUMBLED):
        stop = "ground" if run.status == dop853.GROUND else "tumbled"
        t_end = _event_time(run, k3, stop, float(ground or 0.0), alpha_max)
    n = math.floor(t_end / opts.output_dt_s + 1e-9) + 1
    ts = np.asarray(opts.output_dt_s * np.arange(n), dtype=np.float64)
    if stop and ts[-1] < t_end:
        ts = np.append(ts, t_end)
    hist = dop853.history(run, 0.0, y0)
    ys = dop853.sample(hist, ts)
    acc, status, j = dop853_3d.evaluate3(k3, hist, tau, ts, ys)
    if status != OK:
        raise SolverError(f"simulation of {system.name!r} failed at t = {ts[j]:.4f} s: status {status}")
    result = SimulationResult(columns(ts, ys, acc), derived, system, opts, stop == "ground",
                              rhs_evaluations=run.nfev, engine="compiled", tumbled=stop == "tumbled")
    if stop == "ground":
        result.notes.append(f"ground impact at t = {t_end:.3f} s")
    if stop == "tumbled":
        result.notes.append(f"stopped at t = {t_end:.3f} s: alpha_t reached the end of the aerodynamic tables "
                            f"({math.degrees(alpha_max):.0f} deg), the system tumbled")
    return result


def _raise_for(run: dop853.Run, system: System) -> None:
    status = run.status
    if status in (OK, dop853.GROUND, dop853.TUMBLED):
        return
    where = f"at t = {run.fail_t:.4f} s (state {np.array2string(run.fail_y, precision=4)})"
    if status in (NO_CONVERGENCE, NO_FIXED_POINT):
        raise ConvergenceError(f"apparent-mass loop did not converge {where}")
    if status == ALTITUDE_RANGE:
        raise SolverError(f"simulation of {system.name!r} failed: canopy altitude outside the "
                          f"standard-atmosphere range {where}")
    texts = {dop853.STEP_TOO_SMALL: "Required step size is less than spacing between numbers",
             dop853.NON_FINITE: "non-finite state", dop853.STALLED: "too many right-hand-side evaluations"}
    raise SolverError(f"integration of {system.name!r} failed {where}: {texts.get(status, f'status {status}')}")


def _event_time(run: dop853.Run, k3: Kernel3D, stop: str, ground: float, alpha_max: float) -> float:
    i = run.n_steps - 1
    buf, wk = np.empty(run.y_old.shape[1]), np.zeros(N_WK)

    def f(tt: float) -> float:
        dop853.dense_eval(run.t_old[i], run.t_new[i], run.y_old[i], run.F[i], tt, buf)
        return float(buf[2]) - ground if stop == "ground" else state_alpha(k3, tt, buf, wk) - alpha_max

    lo, hi = float(run.t_old[i]), float(run.t_new[i])
    return lo if f(lo) * f(hi) > 0.0 else float(brentq(f, lo, hi, xtol=1e-9))


def rotation_matrices(quats: Array) -> Array:
    """(N, 3, 3) rotations B -> E of (N, 4) quaternions (scalar first, normalised here)."""
    q0, q1, q2, q3 = (quats / np.linalg.norm(quats, axis=1)[:, None]).T
    return np.stack([
        np.stack([1 - 2 * (q2 * q2 + q3 * q3), 2 * (q1 * q2 - q0 * q3), 2 * (q1 * q3 + q0 * q2)], axis=-1),
        np.stack([2 * (q1 * q2 + q0 * q3), 1 - 2 * (q1 * q1 + q3 * q3), 2 * (q2 * q3 - q0 * q1)], axis=-1),
        np.stack([2 * (q1 * q3 - q0 * q2), 2 * (q2 * q3 + q0 * q1), 1 - 2 * (q1 * q1 + q2 * q2)], axis=-1),
    ], axis=1)


def orientation_enu(ys: Array) -> Array:
    """(N, 4) quaternions (x, y, z, w) of the store frame S (FLU) in ENU from 3-D states."""
    q = ys[:, 3:7] / np.linalg.norm(ys[:, 3:7], axis=1)[:, None]
    # R_ENU_S = D C D with D = diag(1, -1, -1): (w, x, y, z) -> (w, x, -y, -z)
    return np.column_stack([q[:, 1], -q[:, 2], -q[:, 3], q[:, 0]])


def columns(ts: Array, ys: Array, acc: Array) -> dict[str, Array]:
    """The result columns (module docstring) from states and accelerations (kernel layouts)."""
    c = rotation_matrices(ys[:, 3:7])
    vel_e = np.einsum("nij,nj->ni", c, ys[:, 7:10])
    u, v, w, p, q, r = ys[:, 7:13].T
    out: dict[str, Array] = {
        "t": ts, "x_e": ys[:, 0], "altitude": ys[:, 2],
        "theta": np.arctan2(np.hypot(c[:, 0, 2], c[:, 1, 2]), c[:, 2, 2]), "alpha": acc[:, 6],
        "u": u, "w": w, "q": q, "speed": np.linalg.norm(ys[:, 7:10], axis=1), "descent_rate": vel_e[:, 2],
        "k11": acc[:, 8], "k33": acc[:, 9], "delta": acc[:, 7],
        "u_dot": acc[:, 0], "w_dot": acc[:, 2], "q_dot": acc[:, 4],
        "north": 0.0 - ys[:, 1], "v": v, "p": p, "r": r, "v_dot": acc[:, 1], "p_dot": acc[:, 3], "r_dot": acc[:, 5],
    }
    ori = orientation_enu(ys)
    for k, name in enumerate(("orientation_x", "orientation_y", "orientation_z", "orientation_w")):
        out[name] = ori[:, k]
    out.update({"roll": ys[:, 13], "spin_rate": 0.0 - r, "airspeed": acc[:, 11], "wind_east": acc[:, 12],
                "wind_north": 0.0 - acc[:, 13], "wind_up": 0.0 - acc[:, 14], "east_velocity": vel_e[:, 0],
                "north_velocity": 0.0 - vel_e[:, 1]})
    return out

