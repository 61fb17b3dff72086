"""Errors of a 3-D run against truth: RMS of the outputs and the NEES of the kinematic states.

NEES state (NEES_DOF = 10): the attitude error without its heading part (2: the body-frame
rotation error projected on the plane normal to the estimated vertical; the heading is not
observable from an IMU and a barometer and the model does not depend on it), body rates (3),
air-relative velocity (3), altitude (1), vertical wind (1). Truth columns as in
:mod:`.synthetic` (t, q0..q3, p, q, r, u_r, v_r, w_r, altitude, wind_up, and the output names).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.estimation.consistency import chi2_band
from parachute_ros.core.estimation3d.outputs import outputs
from parachute_ros.core.estimation3d.state import GRP_A, GRP_F, IH, IQ, IV, IW, IWUP
from parachute_ros.core.estimation3d.state import rotations as _rot
from parachute_ros.core.evaluation.consistency import nees

Array = NDArray[np.float64]
NEES_DOF = 10
NEES_BLOCK = 8192  # samples per block of the NEES evaluation
RMS_KEYS = {"tilt_deg": ("tilt", True), "total_alpha_deg": ("alpha_t", True),
            "descent_rate_mps": ("descent_rate", False), "horizontal_air_speed_mps": ("horizontal_air_speed", False),
            "spin_rate_dps": ("spin_rate", True)}


def truth_at(truth: dict[str, Array], t: Array) -> dict[str, Array]:
    """Truth columns interpolated to the times ``t`` (s); quaternions renormalised."""
    out = {k: np.interp(t, truth["t"], v) for k, v in truth.items() if k != "t"}
    n = np.sqrt(out["q0"] ** 2 + out["q1"] ** 2 + out["q2"] ** 2 + out["q3"] ** 2)
    for k in ("q0", "q1", "q2", "q3"):
        out[k] = out[k] / n
    out["t"] = np.asarray(t, dtype=float)
    return out


def nees_errors(x: Array, P: Array, tr: dict[str, Array]) -> tuple[Array, Array]:
    """Errors (K, NEES_DOF) estimate - truth and their covariances (K, NEES_DOF, NEES_DOF)."""
    k = x.shape[0]
    b = np.column_stack([tr["q0"], tr["q1"], tr["q2"], tr["q3"]])
    a = x[:, IQ:IQ + 4]
    e = np.empty((k, NEES_DOF))
    T = np.zeros((k, NEES_DOF, P.shape[1]))
    # dq = q_hat^-1 (x) q_true; the error estimate - truth is its inverse: -GRP(dq) (quat_to_grp)
    dq0 = a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1] + a[:, 2] * b[:, 2] + a[:, 3] * b[:, 3]
    dqv = np.column_stack([a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0] - a[:, 2] * b[:, 3] + a[:, 3] * b[:, 2],
                           a[:, 0] * b[:, 2] + a[:, 1] * b[:, 3] - a[:, 2] * b[:, 0] - a[:, 3] * b[:, 1],
                           a[:, 0] * b[:, 3] - a[:, 1] * b[:, 2] + a[:, 2] * b[:, 1] - a[:, 3] * b[:, 0]])
    sgn = np.where(dq0 >= 0.0, 1.0, -1.0)
    g = ((GRP_F / (GRP_A + sgn * dq0)) * sgn)[:, None] * dqv
    v = _rot(a)[:, 2, :]  # the vertical in body axes
    ref = np.where((np.abs(v[:, 0]) < 0.9)[:, None], np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))
    b1 = np.cross(v, ref)
    b1 /= np.linalg.norm(b1, axis=1)[:, None]
    b2 = np.cross(v, b1)
    e[:, 0], e[:, 1] = -np.einsum("ki,ki->k", b1, g), -np.einsum("ki,ki->k", b2, g)
    T[:, 0, 0:3], T[:, 1, 0:3] = b1, b2
    names = [(IW, "p"), (IW + 1, "q"), (IW + 2, "r"), (IV, "u_r"), (IV + 1, "v_r"), (IV + 2, "w_r"),
             (IH, "altitude"), (IWUP, "wind_up")]
    for j, (ix, name) in enumerate(names):
        e[:, 2 + j] = x[:, ix] - tr[name]
        T[:, 2 + j, ix - 1] = 1.0
    cov: Array = T @ P @ T.transpose(0, 2, 1)
    return e, cov


def evaluate(t: Array, x: Array, P: Array, truth: dict[str, Array], z_c: float, *,
             after_s: float = 5.0) -> dict[str, object]:
    """RMS of the outputs and NEES after ``after_s`` (s) of estimates."""
    sel = t >= t[0] + after_s
    tr = truth_at(truth, t[sel])
    o = outputs(x[sel], z_c)
    rms: dict[str, float] = {}
    for key, (name, deg) in RMS_KEYS.items():
        err = o[name] - tr[name]
        rms[key] = float(np.sqrt(np.mean(err**2)) * (180.0 / math.pi if deg else 1.0))
    # in blocks of samples: the (K, NEES_DOF, N) temporaries of a 300 s 400 Hz run would take
    # half a gigabyte at once; every sample's figures are its own, so the values are the same
    idx = np.flatnonzero(sel)
    ns, ratio = np.empty(idx.size), np.empty((idx.size, NEES_DOF))
    for a in range(0, idx.size, NEES_BLOCK):
        b = min(a + NEES_BLOCK, idx.size)
        e, c = nees_errors(x[idx[a:b]], P[idx[a:b]], {k: v[a:b] for k, v in tr.items()})
        ns[a:b] = nees(e, c)
        ratio[a:b] = e**2 / np.diagonal(c, axis1=1, axis2=2)
    lo, hi = chi2_band(NEES_DOF)
    return {"rms": rms, "nees_mean": float(np.mean(ns)),
            "nees_in_band_fraction": float(np.mean((ns >= lo) & (ns <= hi))), "nees_dof": NEES_DOF, "nees": ns,
            "nees_components": np.mean(ratio, axis=0)}


def monte_carlo_nees(series: list[Array]) -> dict[str, float]:
    """Average NEES over runs (truncated to a common length): its mean, the 95 % band of
    chi2(M NEES_DOF) / M, and the fraction of samples inside it."""
    m = len(series)
    n = min(s.size for s in series)
    avg = np.mean([s[:n] for s in series], axis=0)
    lo, hi = chi2_band(NEES_DOF * m)
    return {"runs": m, "mean": float(np.mean(avg)), "band_lo": lo / m, "band_hi": hi / m,
            "in_band_fraction": float(np.mean((avg * m >= lo) & (avg * m <= hi)))}
