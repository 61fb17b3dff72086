"""Figures of the 3-D filter in one steady phase of a real log (issue 17's real-data acceptance).

Against the 3 s barometric-derivative reference of the descent rate
(:func:`parachute_ros.core.evaluation.phased.descent_reference`): the median error and the fraction of
10 s means of (estimate - reference) within +-2 sigma of the filter's own descent-rate sigma
(:func:`parachute_ros.core.evaluation.phased.ten_second_means`); against the Fusion AHRS run on the
same samples: the median tilt difference. NIS in band: the IMU (accelerometer and gyro fused
together, 6 dof) and the barometer (1 dof).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.estimation3d.phased import PhaseRun
from parachute_ros.core.evaluation.consistency import fraction_in_band
from parachute_ros.core.evaluation.phased import ten_second_means
from parachute_ros.core.model.kinematics import imu_point_body

Array = NDArray[np.float64]
NIS_DOF = {"imu": 6, "baro": 1}


def _median(v: Array) -> float | None:
    v = v[np.isfinite(v)]
    return float(np.median(v)) if v.size else None


def phase_figures(pr: PhaseRun, ref_t: Array, ref_v: Array, *, epoch_s: float = 0.0,
                  band_probability: float = 0.95, block_s: float = 10.0) -> dict[str, Any]:
    """The figures of one phase (times in the log's clock: stamps minus ``epoch_s``); None where
    a figure has no samples."""
    c, s = pr.cols, pr.summary
    t = c["t"]
    v, sd = c["descent_rate_mps"], c["descent_rate_std_mps"]
    ref = np.interp(t, ref_t, ref_v, left=np.nan, right=np.nan)
    diff = v - ref
    blocks, inside = ten_second_means(t, diff, sd, block_s)
    dtilt = c["tilt_deg"] - c["baseline_tilt_deg"]
    assert pr.phase.steady is not None
    nis = {k: fraction_in_band(np.asarray(pr.nis[k]), NIS_DOF[k], band_probability) for k in NIS_DOF}
    return {
        "steady_s": [pr.phase.steady[0] - epoch_s, pr.phase.steady[1] - epoch_s], "system": pr.system.name,
        "estimates": int(t.size), "resets": int(s["resets"]), "model_failures": int(s["model_failures"]),
        "left_out": dict(pr.left_out),
        "nis_in_band_fraction": {k: None if math.isnan(f) else f for k, f in nis.items()},
        "nis_median": {k: _median(np.asarray(pr.nis[k])) for k in NIS_DOF},
        "adaptive_variance_scale": dict(pr.scales),
        "model_error_from_data": dict(pr.model_error_from_data),
        "filter_model_error": {"rate_psd": pr.cfg.rate_psd, "velocity_psd": pr.cfg.velocity_psd,
                               "accel_model_std": pr.cfg.accel_model_std,
                               "baro_bias_tau_s": pr.cfg.baro_bias_tau_s, "baro_bias_std": pr.cfg.baro_bias_std},
        "port_error_from_data": None if pr.port_error is None else dataclasses.asdict(pr.port_error),
        "lever_arm_from_data": None if pr.lever_arm is None else dataclasses.asdict(pr.lever_arm),
        "imu_point_body_m": [float(v) for v in imu_point_body(pr.system)],
        "mounting_rpy_deg": list(pr.system.imu.mounting_rpy_deg), "mounting_from_hanging": pr.hanging,
        "descent_rate_median_mps": _median(v),
        "descent_rate_std_median_mps": _median(sd),
        "reference_median_mps": _median(ref),
        "median_error_mps": _median(diff),
        "median_abs_error_mps": _median(np.abs(diff)),
        "ten_s_blocks": blocks, "ten_s_means_within_2sigma_fraction": None if math.isnan(inside) else inside,
        "tilt_median_deg": _median(c["tilt_deg"]),
        "baseline_tilt_median_deg": _median(c["baseline_tilt_deg"]),
        "tilt_median_difference_deg": _median(dtilt),
        "tilt_median_abs_difference_deg": _median(np.abs(dtilt)),
        "spin_rate_median_dps": _median(c["spin_rate_dps"]),
    }
