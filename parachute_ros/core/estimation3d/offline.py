"""Offline run of the 3-D filter: arrays in, ``estimates.csv`` columns and a summary out.

Sensor variances: the sample's covariance diagonal (mean of the three) when the bag gives one,
else :data:`FALLBACK_STD`. The truth of a 3-D synthetic bag (make-bag with a spin, coning or wind
option; :func:`..bag.reader.read_truth`) is mapped by :func:`truth_from_bag` onto the columns of
:mod:`.synthetic`; with it the summary has the ``rms`` block (tilt_deg, total_alpha_deg,
descent_rate_mps, horizontal_air_speed_mps, spin_rate_dps) and the NEES. The summary always
has the counts, the NIS per sensor (mean and fraction inside its 95 % band) and the AHRS
baseline's tilt and descent rate differences.
"""

from __future__ import annotations

import math
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.estimation3d.baseline import ahrs_tilt, baro_rate
from parachute_ros.core.estimation3d.config import Config3D, canopy_offset
from parachute_ros.core.estimation3d.estimator import Estimator3D
from parachute_ros.core.estimation3d.metrics import evaluate, truth_at
from parachute_ros.core.estimation3d.outputs import outputs
from parachute_ros.core.estimation3d.run import Run3D, run_arrays, run_compiled
from parachute_ros.core.estimation3d.state import IQ, N_E, N_OUT_E, quat_model_to_enu
from parachute_ros.core.estimation3d.state import rotations as _rot
from parachute_ros.core.evaluation.consistency import fraction_in_band
from parachute_ros.core.model.system import System

Array = NDArray[np.float64]
FALLBACK_STD = {"accel": 0.05, "gyro": 0.005, "baro": 3.0}  # m/s^2, rad/s, Pa per sample
CSV_COLUMNS = ("t", "tilt_deg", "tilt_azimuth_deg", "total_alpha_deg", "spin_rate_dps", "descent_rate_mps",
               "horizontal_air_speed_mps", "altitude_m", "wind_up_mps", "orientation_x", "orientation_y",
               "orientation_z", "orientation_w", "tilt_std_deg", *(f"attitude_cov_{i}{j}" for i in range(3)
                                                                 for j in range(3)),
               "baseline_tilt_deg")


@dataclass(frozen=True)
class Inputs3D:
    t_imu: Array  # (N,) s
    accel: Array  # (N, 3) m/s^2, IMU axes
    gyro: Array  # (N, 3) rad/s
    accel_var: Array  # (N,) (m/s^2)^2
    gyro_var: Array  # (N,) (rad/s)^2
    t_baro: Array  # (M,) s
    pressure: Array  # (M,) Pa
    baro_var: Array  # (M,) Pa^2


def variance_from_cov(cov: Array, fallback_std: float) -> Array:
    """Per-sample variance from (N, 9) ROS covariances (mean diagonal; unknown -> fallback)."""
    diag = cov[:, [0, 4, 8]]
    given = np.all(np.isfinite(diag), axis=1) & np.any(cov != 0.0, axis=1) & (cov[:, 0] >= 0.0)
    return np.where(given, np.mean(np.abs(diag), axis=1), fallback_std**2)


def truth_from_bag(tr: dict[str, Array]) -> dict[str, Array] | None:
    """Truth columns of :mod:`.synthetic` from a 3-D bag's truth, or None for a planar bag."""
    if "orientation_w" not in tr or "wind_up" not in tr:
        return None
    q_s = np.column_stack([tr["orientation_x"], tr["orientation_y"], tr["orientation_z"], tr["orientation_w"]])
    q = np.column_stack([q_s[:, 3], q_s[:, 0], -q_s[:, 1], -q_s[:, 2]])
    c = _rot(q)
    v = np.column_stack([tr["u"], tr["v"], tr["w"]])
    wind_e = np.column_stack([tr["wind_east"], -tr["wind_north"], -tr["wind_up"]])
    v_r = v - np.einsum("nji,nj->ni", c, wind_e)
    ve = np.einsum("nij,nj->ni", c, v_r)
    out = {"t": tr["t"], "q0": q[:, 0], "q1": q[:, 1], "q2": q[:, 2], "q3": q[:, 3], "p": tr["p"], "q": tr["q"],
           "r": tr["r"], "u_r": v_r[:, 0], "v_r": v_r[:, 1], "w_r": v_r[:, 2], "altitude": tr["altitude"],
           "wind_up": tr["wind_up"], "tilt": tr["tilt"], "alpha_t": tr["alpha_t"], "descent_rate": tr["descent_rate"],
           "horizontal_air_speed": np.hypot(ve[:, 0], ve[:, 1]), "spin_rate": tr["spin_rate"]}
    return out


def estimate(system: System, inputs: Inputs3D, *, cfg: Config3D | None = None, reference: bool = False,
             truth: dict[str, Array] | None = None, after_s: float = 5.0,
             cov_block: int = N_OUT_E) -> tuple[dict[str, Array], dict[str, Any], Run3D]:
    """Run the filter (and the baseline); (CSV columns, summary, run). The run keeps the leading
    ``cov_block`` block of each covariance (``run.P``, :mod:`.run`; N_OUT_E: what the outputs and
    the NEES read, N_E: all)."""
    if not N_OUT_E <= cov_block <= N_E:
        raise ValueError(f"estimate3d: cov_block must be in {N_OUT_E}..{N_E} (the outputs' block), got {cov_block!r}")
    est = Estimator3D(system, cfg or Config3D(), reference=reference)
    runner = run_arrays if reference else run_compiled
    # the baseline in a second thread while the filter runs (its compiled loop releases the GIL)
    with ThreadPoolExecutor(max_workers=1) as pool:
        base = pool.submit(_baseline, system, inputs)
        t0 = time.perf_counter()
        run = runner(est, inputs.t_imu, inputs.accel, inputs.gyro, inputs.accel_var, inputs.gyro_var,
                     inputs.t_baro, inputs.pressure, inputs.baro_var, cov_block=cov_block)
        wall = time.perf_counter() - t0
        tilt_b, rate_b = base.result()
    if run.t.size == 0:
        raise ValueError("estimate3d: no estimate (the bag needs IMU samples after a pressure sample)")
    o = outputs(run.x, canopy_offset(est.model))
    tilt_b_at = np.interp(run.t, inputs.t_imu, tilt_b)
    att = run.P[:, 0:3, 0:3]
    tilt_std = _tilt_std(run.x, att)
    cols: dict[str, Array] = {
        "t": run.t, "tilt_deg": np.degrees(o["tilt"]), "tilt_azimuth_deg": np.degrees(o["tilt_azimuth"]),
        "total_alpha_deg": np.degrees(o["alpha_t"]), "spin_rate_dps": np.degrees(o["spin_rate"]),
        "descent_rate_mps": o["descent_rate"], "horizontal_air_speed_mps": o["horizontal_air_speed"],
        "altitude_m": o["altitude"], "wind_up_mps": o["wind_up"],
    }
    ori = quat_model_to_enu(run.x[:, IQ:IQ + 4])
    for k, name in enumerate(("x", "y", "z", "w")):
        cols[f"orientation_{name}"] = ori[:, k]
    cols["tilt_std_deg"] = np.degrees(tilt_std)
    for i in range(3):
        for j in range(3):
            cols[f"attitude_cov_{i}{j}"] = att[:, i, j]
    cols["baseline_tilt_deg"] = np.degrees(tilt_b_at)
    rate_b_at = np.interp(run.t, inputs.t_baro, rate_b)
    ok_b = np.isfinite(rate_b_at) & np.isfinite(tilt_b_at)
    summary: dict[str, Any] = {
        "samples": {"imu": int(inputs.t_imu.size), "baro": int(inputs.t_baro.size), "estimates": int(run.t.size)},
        "resets": run.counts.resets, "model_failures": run.counts.model_failures, "gated": dict(run.counts.gated),
        "nis": {k: {"mean": float(np.nanmean(v)) if v.size else math.nan,
                    "in_band_fraction": fraction_in_band(v, 6 if k == "imu" else 1)} for k, v in run.nis.items()},
        "baseline": {"median_tilt_difference_deg":
                     float(np.median(cols["tilt_deg"][ok_b] - np.degrees(tilt_b_at[ok_b])))
                     if ok_b.any() else math.nan,
                     "median_descent_rate_difference_mps": float(np.median(o["descent_rate"][ok_b] - rate_b_at[ok_b]))
                     if ok_b.any() else math.nan},
        "wall_s": wall,
        "real_time_factor": float((inputs.t_imu[-1] - inputs.t_imu[0]) / wall) if wall > 0 else math.nan,
        "wind_estimated": "vertical wind and gust acceleration only (horizontal wind unobservable without GNSS)",
    }
    if truth is not None:
        ev = evaluate(run.t, run.x, run.P, truth, canopy_offset(est.model), after_s=after_s)
        summary["rms"] = ev["rms"]
        summary["after_s"] = after_s
        summary["nees"] = {"mean": ev["nees_mean"], "in_band_fraction": ev["nees_in_band_fraction"],
                           "dof": ev["nees_dof"]}
        sel = run.t >= run.t[0] + after_s
        tr = truth_at(truth, run.t[sel])
        summary["baseline"]["rms_tilt_deg"] = float(np.degrees(np.sqrt(np.nanmean((tilt_b_at[sel] - tr["tilt"]) ** 2))))
        err_b = rate_b_at[sel] - tr["descent_rate"]
        summary["baseline"]["rms_descent_rate_mps"] = float(np.sqrt(np.nanmean(err_b**2)))
    return cols, summary, run


def _baseline(system: System, inputs: Inputs3D) -> tuple[Array, Array]:
    """The AHRS baseline's tilt (rad) at every IMU sample and the barometric descent rate (m/s)
    at every pressure."""
    tilt = ahrs_tilt(system, inputs.t_imu, inputs.accel, inputs.gyro)
    _, rate = baro_rate(system, inputs.t_baro, inputs.pressure, inputs.baro_var)
    return tilt, rate


def _tilt_std(x: Array, att: Array) -> Array:
    """1-sigma of the tilt (rad): the attitude covariance along the tilt's rotation axis."""
    c = _rot(x[:, IQ:IQ + 4])
    v = c[:, 2, :]  # vertical in B
    ax = np.cross(v, np.array([0.0, 0.0, 1.0]))  # axis of the tilt rotation (body z -> vertical)
    n = np.linalg.norm(ax, axis=1)
    ax = np.where(n[:, None] > 1e-9, ax / np.maximum(n, 1e-12)[:, None], np.array([1.0, 0.0, 0.0]))
    out: Array = np.sqrt(np.maximum(np.einsum("ni,nij,nj->n", ax, att, ax), 0.0))
    return out
