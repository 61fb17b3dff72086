"""The model-free baseline (:mod:`.baseline`) over a whole :class:`.series.SampleSeries`.

The measurements (tilt, pitch rate, gyro variance, barometric altitude and its variance) are
computed for all samples at once with the formulas of :class:`.baseline.BaselineEstimator`;
the two small Kalman recursions run in one compiled loop (:func:`_recursions`). The columns are
those of the per-sample baseline's estimates (tests/test_stream.py compares them).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.evaluation.baseline import GYRO_BIAS_RW, TILT_STD_DEG, VERTICAL_ACCEL_STD
from parachute_ros.core.jit import jit
from parachute_ros.core.model import atmosphere
from parachute_ros.core.model.kinematics import sensor_from_body
from parachute_ros.core.model.system import System
from parachute_ros.core.sensors.series import BAROMETER, IMU, SampleSeries

if TYPE_CHECKING:
    from parachute_ros.core.estimation.config import EstimatorConfig

Array = NDArray[np.float64]
IntArray = NDArray[np.int64]
NAMES = ("t", "theta", "theta_std", "altitude", "altitude_std", "descent_rate", "descent_rate_std")


@jit
def _recursions(kind: IntArray, t: Array, tilt: Array, w: Array, gv: Array, h: Array, r: Array,
                valid: NDArray[np.bool_], prm: Array) -> tuple[Array, NDArray[np.bool_]]:
    """Both baseline filters over the samples: (rows (K, 7) of NAMES, produced (K,)).
    prm = (theta0 var, bias0 var, tilt var, bias random walk^2, vertical accel^2)."""
    k_total = kind.size
    rows = np.full((k_total, 7), math.nan)
    produced = np.zeros(k_total, dtype=np.bool_)
    th, bias, p00, p01, p11, tp, have_p = 0.0, 0.0, 0.0, 0.0, 0.0, -math.inf, False
    hb, vb, q00, q01, q11, tb, have_b = 0.0, 0.0, 0.0, 0.0, 0.0, -math.inf, False
    for k in range(k_total):
        if not valid[k]:
            continue
        if kind[k] == 0:
            if t[k] <= tp:
                continue
            if not have_p:
                th, bias, p00, p01, p11, have_p = tilt[k], 0.0, prm[0], 0.0, prm[1], True
            else:
                dt = t[k] - tp
                th = th + (w[k] - bias) * dt
                # F P F^T + Q with F = [[1, -dt], [0, 1]]
                a00 = p00 - dt * p01 - dt * (p01 - dt * p11) + gv[k] * dt * dt
                a01 = p01 - dt * p11
                a11 = p11 + prm[3] * dt
                y = tilt[k] - th
                s = a00 + prm[2]
                k0, k1 = a00 / s, a01 / s
                th, bias = th + k0 * y, bias + k1 * y
                p00, p01, p11 = a00 - k0 * a00, a01 - k0 * a01, a11 - k1 * a01
            tp = t[k]
        else:
            if t[k] <= tb:
                continue
            if not have_b:
                hb, vb, q00, q01, q11, have_b = h[k], 0.0, r[k], 0.0, 2500.0, True
            else:
                dt = t[k] - tb
                acc = prm[4]
                hb = hb + dt * vb
                a00 = q00 + dt * q01 + dt * (q01 + dt * q11) + acc * dt**3 / 3.0
                a01 = q01 + dt * q11 + acc * dt**2 / 2.0
                a11 = q11 + acc * dt
                y = h[k] - hb
                s = a00 + r[k]
                k0, k1 = a00 / s, a01 / s
                hb, vb = hb + k0 * y, vb + k1 * y
                q00, q01, q11 = a00 - k0 * a00, a01 - k0 * a01, a11 - k1 * a01
            tb = t[k]
        produced[k] = True
        rows[k, 0] = t[k]
        if have_p:
            rows[k, 1], rows[k, 2] = th, math.sqrt(p00)
        if have_b:
            rows[k, 3], rows[k, 4] = hb, math.sqrt(q00)
            rows[k, 5], rows[k, 6] = -vb, math.sqrt(q11)
    return rows, produced


def baseline_columns(series: SampleSeries, system: System, cfg: EstimatorConfig
                     ) -> dict[str, Array]:
    """Columns NAMES of the baseline's estimates over ``series`` (one row per estimate)."""
    k_total = len(series)
    t = series.t
    r_bs = sensor_from_body(system).T
    tilt, w, gv = np.zeros(k_total), np.zeros(k_total), np.zeros(k_total)
    h, r = np.zeros(k_total), np.zeros(k_total)
    valid = np.zeros(k_total, dtype=bool)
    with np.errstate(all="ignore"):
        imu = np.flatnonzero(series.kind == IMU)
        if imu.size:
            i = series.index[imu]
            f = series.imu.accel[i] @ r_bs.T
            wb = (series.imu.gyro[i] @ r_bs.T)[:, 1]
            cov = series.imu.gyro_cov[i].reshape(-1, 3, 3)
            given = np.any(cov != 0.0, axis=(1, 2))
            var_m = np.maximum(np.einsum("j,kjl,l->k", r_bs[1], cov, r_bs[1]), 0.0)
            gv[imu] = np.where(given, var_m, cfg.gyro.noise_std ** 2)
            tilt[imu] = np.arctan2(f[:, 0], -f[:, 2])
            w[imu] = wb
            valid[imu] = np.all(np.isfinite(f), axis=1) & np.isfinite(wb) & np.isfinite(t[imu])
        baro = np.flatnonzero(series.kind == BAROMETER)
        if baro.size:
            j = series.index[baro]
            p, var = series.baro.pressure_pa[j], series.baro.variance_pa2[j]
            lo = float(atmosphere.pressure(atmosphere.H_MAX_M))
            hi = float(atmosphere.pressure(atmosphere.H_MIN_M))
            ok = np.isfinite(p) & np.isfinite(t[baro]) & (p >= lo) & (p <= hi)
            ok &= np.isnan(var) | (np.isfinite(var) & (var >= 0.0))
            hh = np.asarray(atmosphere.altitude_from_pressure(np.where(ok, p, hi)), dtype=float)
            var_p = np.where(np.isnan(var) | (var == 0.0), cfg.baro.noise_std ** 2, var)
            rho_g = np.asarray(atmosphere.density_clamped(hh), dtype=float) * system.gravity_mps2
            h[baro], r[baro] = hh, var_p / rho_g**2
            valid[baro] = ok
    prm = np.array([math.radians(cfg.initial.theta_std_deg) ** 2,
                    cfg.initial.gyro_bias_std ** 2,
                    math.radians(TILT_STD_DEG) ** 2, GYRO_BIAS_RW ** 2, VERTICAL_ACCEL_STD ** 2])
    rows, produced = _recursions(series.kind, np.ascontiguousarray(t), tilt, w, gv, h, r, valid,
                                 prm)
    sel = rows[produced]
    return {name: np.ascontiguousarray(sel[:, c]) for c, name in enumerate(NAMES)}
