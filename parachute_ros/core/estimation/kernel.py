"""Compiled model of the UKF: process model, RK4 and measurement models per sigma point.

The filter's process and measurement models (the equations: docs/model.md §2, §6, §9 and the
"Process model" and "Measurement models" sections of msg_docs/estimator.md), written as scalar
loops over the rows of a sigma-point array and compiled with numba (:func:`..jit.jit`, cached on
disk); the filter algebra around them is in :mod:`.steps`. The density is clamped into the
atmosphere table, so no sigma point raises. A constant apparent mass takes the forces and the
linear solve of :mod:`..kernel` with the per-point coefficients, variable tables the delta loop
of :func:`..fastpath.accel`; sin and cos of the pitch are taken once per model evaluation. Rows
equal to row 0 where a model reads them (the sigma points of the sensor-bias columns,
``StateLayout.dynamic``) reuse row 0's model evaluation: exactly the same numbers.

Layout and constants travel as :class:`FilterData` (arrays, see :func:`pack_filter`); the
compiled entry points take its parts as plain tuples and arrays (:meth:`FilterData.args`), which
numba unboxes faster than nested named tuples. Failures come back as status codes;
:mod:`.compiled` raises them as exceptions.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple, TypeVar, cast

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.estimation.budget import DISTURBANCE_TAU_S
from parachute_ros.core.estimation.state import StateLayout
from parachute_ros.core.jit import AVAILABLE, jit
from parachute_ros.core.jit_cache import CacheGroup, keep_fresh
from parachute_ros.core.model import atmosphere
from parachute_ros.core.model import kernel as core_kernel
from parachute_ros.core.model.apparent_mass import ConstantApparentMass
from parachute_ros.core.model.dynamics import ModelParams
from parachute_ros.core.model.fastpath import accel as accel_loop
from parachute_ros.core.model.kernel import (
    GRAV,
    K11C,
    K33C,
    N_OUT,
    OK,
    VARIABLE,
    ZC,
    KernelData,
    pack,
)

Array = NDArray[np.float64]
IntArray = NDArray[np.int64]
F = TypeVar("F", bound=Callable[..., Any])


def inline(func: F) -> F:
    """Compiled and inlined into its compiled callers (``numba.njit(inline="always")``): no call
    boundary, so the arrays of the data tuples are not passed (and reference-counted) per call.
    Not cached by itself (the callers are)."""
    if not AVAILABLE:
        return func
    import numba

    return cast(F, numba.njit(inline="always")(func))


def _inline_core(func: Any) -> Any:
    """A function of :mod:`..kernel`, recompiled for inlining (same source)."""
    return inline(getattr(func, "py_func", func))


_HERE = Path(__file__).resolve()
#: the cache of this module, :mod:`.steps` and :mod:`.blocks`, dropped together when a module
#: they inline changed: numba checks only a function's own file; the inlined code of
#: :mod:`..kernel`, :mod:`..fastpath` and of this module (inside :mod:`.steps`) would otherwise
#: stay stale in the cache (:mod:`..jit_cache`)
CACHE_GROUP = CacheGroup(
    anchor=_HERE, modules=("kernel", "steps", "blocks"), marker="estimator_kernel.sha256",
    sources=(_HERE, _HERE.parent / "steps.py", _HERE.parent / "blocks.py", _HERE.parents[1] / "model" / "kernel.py",
             _HERE.parents[1] / "model" / "fastpath.py",
             _HERE.parents[1] / "jit.py", _HERE.parents[1] / "jit_cache.py"))


def _drop_stale_cache() -> None:
    """Drop the cache of :data:`CACHE_GROUP` unless it belongs to the current sources."""
    keep_fresh(CACHE_GROUP)


if AVAILABLE:
    _drop_stale_cache()

pchip = _inline_core(core_kernel.pchip)
solve_linear = _inline_core(core_kernel.solve_linear)
density = _inline_core(core_kernel.density)
_forces = _inline_core(core_kernel.forces_of)

# indices into FilterData.idx (-1: state absent); I_LAGR: the rates of a second-order Pade lag
I_N, I_DIST, I_LOGK, I_GYRO, I_ACCEL, I_BARO, I_DRAG, I_LAG, I_DYN, I_GSCALE, I_LAGR, I_WIND = range(12)
# indices into FilterData.cst
C_TAU_LAG, C_TAU_D, C_XP, C_ZP, C_HMIN, C_HMAX, C_HEUN, C_TAU_WIND = range(8)
#: largest stable substep / tau of the Pade lag states by (order, integrator): |R(h s)| <= 1 for
#: the integrator's amplification R at their poles s tau = -2 (order 1), -3 +- i sqrt(3) (order 2)
LAG_STEP_LIMIT = {(1, "rk4"): 1.3926, (2, "rk4"): 0.8198, (1, "heun"): 1.0, (2, "heun"): 0.6265}
ACCEL, GYRO, BARO, ORIENTATION = range(4)  # sensor codes of innovate()
SENSOR_CODES = {"accel": ACCEL, "gyro": GYRO, "baro": BARO, "orientation": ORIENTATION}


Tables = tuple[Array, Array, Array, Array, Array, Array, Array, Array, Array, Array, Array]


class FilterData(NamedTuple):
    model: KernelData  # equations of motion (core.kernel.pack)
    idx: IntArray  # state indices, layout above
    cst: Array  # constants, layout above
    atm_lp: Array  # log pressure on model.atm_h (Pa)

    def args(self) -> tuple[Tables, IntArray, Array, Array]:
        """(tables, idx, cst, atm_lp): the leading arguments of the compiled entry points."""
        return cast(Tables, tuple(self.model)), self.idx, self.cst, self.atm_lp


def pack_filter(params: ModelParams, layout: StateLayout, imu_point: Array, *, tau_s: float,
                integrator: str, wind_tau_s: float = 10.0) -> FilterData:
    """Flatten the filter's model for the compiled kernel: ``imu_point`` (x_P, y_P, z_P) in body
    axes from O, m; ``tau_s`` the Pade lag, s (0: none); ``integrator`` rk4 or heun;
    ``wind_tau_s`` the correlation time of the vertical wind state ``wind_up``, s."""
    lo = layout
    if not (params.am.variable or isinstance(params.am, ConstantApparentMass)):
        raise TypeError(f"compiled UKF: unsupported apparent-mass model {params.am!r}")

    def opt(name: str) -> int:
        i = lo.optional(name)
        return -1 if i is None else i

    idx = np.array([lo.n, opt("dist_u"), opt("log_k11"), opt("gyro_bias"), opt("accel_bias_x"),
                    opt("baro_bias"), opt("log_drag_scale"), opt("lag_uc"), lo.dynamic,
                    opt("gyro_scale"), opt("lag_uc_rate"), opt("wind_up")],
                   dtype=np.int64)
    cst = np.array([tau_s, DISTURBANCE_TAU_S, float(imu_point[0]), float(imu_point[2]),
                    atmosphere.H_MIN_M, atmosphere.H_MAX_M, 1.0 if integrator == "heun" else 0.0,
                    float(wind_tau_s)])
    _, _, atm_lp = atmosphere._grid()
    return FilterData(pack(params), idx, cst, np.ascontiguousarray(atm_lp))


def scratch_for(f: FilterData) -> Array | None:
    """The ``scratch`` argument of the kernels: None (constant apparent mass) or a work array."""
    return None if f.model.prm[VARIABLE] == 0.0 else np.empty(N_OUT)


@inline
def _clamped_altitude(cst: Array, h: float) -> float:
    """As ``np.clip(np.nan_to_num(h), H_MIN, H_MAX)``."""
    if math.isnan(h):
        h = 0.0
    return float(min(max(h, cst[C_HMIN]), cst[C_HMAX]))


@inline
def parameters(prm: Array, idx: IntArray, x: Array) -> tuple[float, float, float]:
    """(k11, k33, sqrt(drag scale)) of a state (constant within a prediction: random walks)."""
    k11, k33, root = prm[K11C], prm[K33C], 1.0
    if idx[I_LOGK] >= 0:
        k11 = k11 * math.exp(min(max(x[idx[I_LOGK]], -5.0), 5.0))
        k33 = k33 * math.exp(min(max(x[idx[I_LOGK] + 1], -5.0), 5.0))
    if idx[I_DRAG] >= 0:
        root = math.exp(0.5 * min(max(x[idx[I_DRAG]], -10.0), 10.0))
    return k11, k33, root


@inline
def body_accelerations(t: Tables, idx: IntArray, cst: Array, x: Array, sn: float, cs: float,
                       k11: float, k33: float, root: float, scratch: Array | None
                       ) -> tuple[float, float, float, int]:
    """(u', w', q', status) of one state: model accelerations plus disturbance states.
    (sn, cs) = (sin, cos) of its pitch x[1]; (k11, k33, root) from :func:`parameters`.
    ``scratch``: None for a constant apparent mass (numba then compiles the constant path alone,
    which is much faster), else an array of N_OUT for the delta loop of the variable tables."""
    prm, cn_x, cn_c, ct_x, ct_c, atm_h, atm_lr = t[0], t[1], t[2], t[3], t[4], t[9], t[10]
    th, u, w, q = x[1], x[2], x[3], x[4]
    rho = density(atm_h, atm_lr, _clamped_altitude(cst, x[0] - prm[ZC] * cs))
    lag = idx[I_LAG] >= 0 or idx[I_DRAG] >= 0
    uc, wc = u + q * prm[ZC], w
    if idx[I_LAGR] >= 0:  # second-order Pade: v - tau x2 (:func:`derivative`)
        uc = uc - cst[C_TAU_LAG] * x[idx[I_LAGR]]
        wc = wc - cst[C_TAU_LAG] * x[idx[I_LAGR] + 1]
    elif idx[I_LAG] >= 0:  # first-order Pade: 2 x - v
        uc = 2.0 * x[idx[I_LAG]] - uc
        wc = 2.0 * x[idx[I_LAG] + 1] - wc
    if idx[I_DRAG] >= 0:
        uc, wc = root * uc, root * wc
    if scratch is None:  # constant apparent mass (a compile-time branch)
        fx, fz, mo = _forces(prm, cn_x, cn_c, ct_x, ct_c, rho, core_kernel.Motion(sn, cs, u, w, q, uc, wc))
        ud, wd, qd = solve_linear(prm, rho, k11, k33, u, w, q, fx, fz, mo)
    else:
        d = KernelData(prm, cn_x, cn_c, ct_x, ct_c, t[5], t[6], t[7], t[8], atm_h, atm_lr)
        status = accel_loop(d, core_kernel.Planar(th, u, w, q, x[0]), core_kernel.Canopy(lag, uc, wc, rho), 0.0,
                            scratch)
        if status != OK:
            return 0.0, 0.0, 0.0, status
        ud, wd, qd = scratch[0], scratch[1], scratch[2]
    if idx[I_DIST] >= 0:
        i = idx[I_DIST]
        ud, wd, qd = ud + x[i], wd + x[i + 1], qd + x[i + 2]
    return ud, wd, qd, OK


@inline
def derivative(t: Tables, idx: IntArray, cst: Array, x: Array, k11: float, k33: float,
               root: float, out: Array, scratch: Array | None) -> int:
    """Time derivative of one state into ``out``.

    The Pade lag of the canopy velocity v (u_c and w), e^(-s tau) of order 1,
    (1 - s tau/2) / (1 + s tau/2): x' = (2 / tau) (v - x), lagged v = 2 x - v; of order 2,
    (1 - s tau/2 + s^2 tau^2/12) / (1 + s tau/2 + s^2 tau^2/12): x1' = x2,
    x2' = (12 / tau^2) (v - x1 - (tau/2) x2), lagged v = v - tau x2 (x1 = lag_uc, lag_w;
    x2 = their rates). Both are steady at x = x1 = v, x2 = 0.

    With the vertical wind ``wind_up`` (ENU up, first-order Gauss-Markov, correlation time
    cst[C_TAU_WIND]) u and w are the velocity relative to the air: altitude' = the climb rate
    relative to the air + wind_up. The accelerometer sees the inertial acceleration, which
    differs from the air-relative u', w' by the wind's own derivative (rotated into body axes);
    the model leaves it out: it is the Gauss-Markov state's white driving noise, treated as
    process noise."""
    prm = t[0]
    sn, cs = math.sin(x[1]), math.cos(x[1])
    ud, wd, qd, status = body_accelerations(t, idx, cst, x, sn, cs, k11, k33, root, scratch)
    if status != OK:
        return status
    u, w, q = x[2], x[3], x[4]
    out[:] = 0.0
    out[0] = -(-u * sn + w * cs)
    out[1] = q
    out[2], out[3], out[4] = ud, wd, qd
    if idx[I_DIST] >= 0:
        i = idx[I_DIST]
        for k in range(3):
            out[i + k] = -x[i + k] / cst[C_TAU_D]
    if idx[I_LAG] >= 0 and cst[C_TAU_LAG] > 0.0:
        i, j, tau = idx[I_LAG], idx[I_LAGR], cst[C_TAU_LAG]
        if j >= 0:
            k12, half = 12.0 / (tau * tau), 0.5 * tau
            out[i], out[i + 1] = x[j], x[j + 1]
            out[j] = k12 * (u + q * prm[ZC] - x[i] - half * x[j])
            out[j + 1] = k12 * (w - x[i + 1] - half * x[j + 1])
        else:
            k2 = 2.0 / tau
            out[i] = k2 * (u + q * prm[ZC] - x[i])
            out[i + 1] = k2 * (w - x[i + 1])
    if idx[I_WIND] >= 0:  # u, w relative to the air: the altitude also moves with the air
        i = idx[I_WIND]
        out[0] += x[i]
        out[i] = -x[i] / cst[C_TAU_WIND]
    return OK


# explicit Runge-Kutta tableaux as used here: stage s evaluates f at y + C[s] h k_(s-1); the
# step is y + (h / D) sum_s W[s] k_s (classical RK4: C = 0, 1/2, 1/2, 1, W = 1, 2, 2, 1, D = 6;
# Heun, the explicit trapezoid: C = 0, 1, W = 1, 1, D = 2)
RK4_C, RK4_W = np.array([0.0, 0.5, 0.5, 1.0]), np.array([1.0, 2.0, 2.0, 1.0])
HEUN_C, HEUN_W = np.array([0.0, 1.0]), np.array([1.0, 1.0])


@inline
def rk4(t: Tables, idx: IntArray, cst: Array, y: Array, dt: float, substeps: int, yt: Array,
        k: Array, acc: Array, scratch: Array | None) -> int:
    """Classical RK4 (or Heun's method when cst[C_HEUN] is set) of one state ``y`` (in place)
    over dt in ``substeps`` equal steps. ``k`` and ``acc``: work arrays of y's size. One loop
    over the stages, so the model is compiled once, not once per stage."""
    prm = t[0]
    n = y.size
    h = dt / substeps
    k11, k33, root = parameters(prm, idx, y)
    heun = cst[C_HEUN] != 0.0
    c_s = HEUN_C if heun else RK4_C
    w_s = HEUN_W if heun else RK4_W
    div = 2.0 if heun else 6.0
    for _ in range(substeps):
        for i in range(n):
            acc[i] = 0.0
        for stage in range(c_s.size):
            if stage == 0:
                for i in range(n):
                    yt[i] = y[i]
            else:
                a = c_s[stage] * h
                for i in range(n):
                    yt[i] = y[i] + a * k[i]
            s = derivative(t, idx, cst, yt, k11, k33, root, k, scratch)
            if s != OK:
                return s
            for i in range(n):
                acc[i] += w_s[stage] * k[i]
        for i in range(n):
            y[i] = y[i] + (h / div) * acc[i]
    return OK


@inline
def same_leading(xs: Array, r: int, ref: int, count: int) -> bool:
    """Whether row r of ``xs`` equals row ``ref`` in its first ``count`` entries (exactly)."""
    for i in range(count):  # noqa: SIM110 (a loop numba compiles; no generator)
        if xs[r, i] != xs[ref, i]:
            return False
    return True


@inline
def propagate_rows(t: Tables, idx: IntArray, cst: Array, xs: Array, dt: float, substeps: int,
                   out: Array, scratch: Array | None) -> tuple[int, int]:
    """RK4 of every row of ``xs`` into ``out``: (status, failing row).

    A row whose dynamic states (the first ``idx[I_DYN]``, see ``StateLayout.dynamic``) equal
    row 0's gets row 0's result for them and keeps its sensor biases (whose derivative is
    zero, so RK4 leaves them unchanged): the same numbers as integrating it, without the work.
    """
    rows, n = xs.shape
    d = idx[I_DYN]
    y, yt, k, acc = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    for r in range(rows):
        if r > 0 and same_leading(xs, r, 0, d):
            for i in range(d):
                out[r, i] = out[0, i]
            for i in range(d, n):
                out[r, i] = xs[r, i]
            continue
        for i in range(n):
            y[i] = xs[r, i]
        status = rk4(t, idx, cst, y, dt, substeps, yt, k, acc, scratch)
        if status != OK:
            return status, r
        for i in range(n):
            out[r, i] = y[i]
    return OK, -1


@jit
def propagate_many(t: Tables, idx: IntArray, cst: Array, xs: Array, dt: float, substeps: int,
                   scratch: Array | None) -> tuple[Array, int, int]:
    """RK4 of every row of ``xs`` over dt in ``substeps`` equal steps: (rows, status, row).
    ``scratch``: see :func:`body_accelerations` (:func:`scratch_for`)."""
    out = np.empty_like(xs)
    status, row = propagate_rows(t, idx, cst, xs, dt, substeps, out, scratch)
    return out, status, row


@inline
def measure_rows(t: Tables, idx: IntArray, cst: Array, atm_lp: Array, sensor: int, xs: Array,
                 theta_measured: float, zs: Array, scratch: Array | None) -> int:
    """Predicted measurement of every row of ``xs`` into the rows of ``zs`` (module docstring);
    one loop per sensor, rows indexed in place (no views).

    The model part of a row that equals row 0 where the model reads it (accelerometer: the
    dynamic states; barometer: altitude and pitch) is row 0's; its own bias is added."""
    rows, n = xs.shape
    if sensor == ACCEL:
        y = np.empty(n)
        prm = t[0]
        xp, zp, g = cst[C_XP], cst[C_ZP], prm[GRAV]
        ia, d = idx[I_ACCEL], idx[I_DYN]
        fx0, fz0 = 0.0, 0.0
        for r in range(rows):
            if r > 0 and same_leading(xs, r, 0, d):
                fx, fz = fx0, fz0
            else:
                for i in range(n):
                    y[i] = xs[r, i]
                k11, k33, root = parameters(prm, idx, y)
                sn, cs = math.sin(y[1]), math.cos(y[1])
                ud, wd, qd, status = body_accelerations(t, idx, cst, y, sn, cs, k11, k33, root,
                                                        scratch)
                if status != OK:
                    return status
                u, w, q = y[2], y[3], y[4]
                fx = ud + q * w + qd * zp - q * q * xp + g * sn
                fz = wd - q * u - qd * xp - q * q * zp - g * cs
                if r == 0:
                    fx0, fz0 = fx, fz
            zs[r, 0] = fx + xs[r, ia]
            zs[r, 1] = fz + xs[r, ia + 1]
    elif sensor == GYRO:  # (1 + gyro_scale) q + gyro bias; gyro_scale a consider state
        ig, isc = idx[I_GYRO], idx[I_GSCALE]
        for r in range(rows):
            scale = 1.0 + xs[r, isc] if isc >= 0 else 1.0
            zs[r, 0] = scale * xs[r, 4] + xs[r, ig]
    elif sensor == BARO:
        atm_h, ib = t[9], idx[I_BARO]
        p0 = 0.0
        for r in range(rows):
            if r > 0 and same_leading(xs, r, 0, 2):
                p = p0
            else:
                th = xs[r, 1]
                hb = _clamped_altitude(cst, xs[r, 0] + cst[C_XP] * math.sin(th)
                                       - cst[C_ZP] * math.cos(th))
                p = density(atm_h, atm_lp, hb)
                if r == 0:
                    p0 = p
            zs[r, 0] = p + xs[r, ib]
    else:
        for r in range(rows):
            zs[r, 0] = (xs[r, 1] - theta_measured + math.pi) % (2.0 * math.pi) - math.pi
    return OK


@jit
def measure_many(t: Tables, idx: IntArray, cst: Array, atm_lp: Array, sensor: int, xs: Array,
                 theta_measured: float, scratch: Array | None) -> tuple[Array, int]:
    """:func:`measure_rows` of every row of ``xs``: (rows (k, m), status)."""
    zs = np.empty((xs.shape[0], 2 if sensor == ACCEL else 1))
    status = measure_rows(t, idx, cst, atm_lp, sensor, xs, theta_measured, zs, scratch)
    return zs, status
