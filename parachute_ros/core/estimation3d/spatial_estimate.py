"""One estimate of the 3-D filter, with standard deviations: what the live node publishes.

Values are the outputs (:mod:`.outputs`) of the filter's mean state. Their standard deviations
come from the unscented transform of the covariance of the error components they depend on
(attitude, rates, air velocity, altitude, vertical wind: ``N_OUT_E`` = 11): the outputs of the
2n sigma points x (+) +-sqrt(n) L e_j (L the lower Cholesky factor of that block) about the mean's;
unlike a Jacobian this stays meaningful where an output is a magnitude near zero (tilt, alpha_t,
horizontal speed), whose spread the sigma points see and a derivative of |.| at 0 does not.

Frames (msg_docs/topics.md): the store frame S is FLU (x = body x, y = -body y, z = -body z);
``orientation`` is S in ENU (x, y, z, w); ``pose_covariance`` is the 6x6 ROS pose covariance
(x, y, z in ENU: x, y not estimated, :data:`UNOBSERVED_VARIANCE`; z the altitude; then the
attitude error as a rotation about the ENU axes); ``twist_covariance`` the 6x6 of the twist in S
(air-relative velocity of O, body rates).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.estimation3d.outputs import I_AZIMUTH, N_ROW, ROW_NAMES, output_rows
from parachute_ros.core.estimation3d.state import IH, IQ, IV, IW, N_OUT_E, N_X, from_error, rotation, to_error
from parachute_ros.core.estimation3d.ukf import cholesky_lower
from parachute_ros.core.jit import jit

Array = NDArray[np.float64]
UNOBSERVED_VARIANCE = 1.0e6  # m^2, horizontal position (not estimated)
S_FLU = np.diag([1.0, -1.0, -1.0])  # store frame S from body B (and back)
_E_TO_ENU = np.diag([1.0, -1.0, -1.0])  # ENU from the model earth frame E (east, south, down)
_FLIP6 = np.diag([1.0, -1.0, -1.0, 1.0, -1.0, -1.0])  # twist (velocity, rates) of S from B
SCALARS = ROW_NAMES


@dataclass(frozen=True)
class SpatialEstimate:
    """The 3-D filter's estimate at ``t`` (SI units, angles rad; ``<name>_std``: 1 sigma)."""

    t: float  # s, stamp of the sample that produced it (a barometer sample: the filter time)
    values: Mapping[str, float]  # SCALARS (u, v, w and p, q, r in B, air-relative)
    stds: Mapping[str, float]
    orientation: tuple[float, float, float, float]  # x, y, z, w of S in ENU
    pose_covariance: tuple[float, ...]  # 36, row-major
    twist_covariance: tuple[float, ...]  # 36, row-major
    nis: Mapping[str, float]  # NIS of the measurements of this step (imu: 6 dof, baro: 1)
    accepted: bool
    source: str  # imu | baro | init

    def __getattr__(self, name: str) -> float:
        """``e.tilt``, ``e.tilt_std``: the scalars by name."""
        values, stds = self.__dict__.get("values", {}), self.__dict__.get("stds", {})
        if name in values:
            return float(values[name])
        if name.endswith("_std") and name[:-4] in stds:
            return float(stds[name[:-4]])
        raise AttributeError(name)

    @property
    def theta(self) -> float:
        """The tilt under the planar estimate's name (the node's pitch field: pitch = tilt)."""
        return float(self.values["tilt"])

    @property
    def parameters(self) -> Mapping[str, float]:
        """Learned constants shown in diagnostics (the 3-D filter learns none: sensor biases are
        in the covariance's states)."""
        return {}

    @property
    def covariance(self) -> tuple[float, ...]:
        """Every covariance entry the estimate carries (the finiteness check sums them)."""
        return self.pose_covariance + self.twist_covariance

    def row(self) -> dict[str, float]:
        """Values and standard deviations as a flat mapping (CSV columns, finiteness check)."""
        out: dict[str, float] = {"t": self.t}
        for name in SCALARS:
            out[name] = float(self.values[name])
            out[f"{name}_std"] = float(self.stds[name])
        return out


@jit
def moments(x: Array, P: Array, z_c: float, e: Array, L: Array, X: Array, rows: Array, values: Array,
            stds: Array) -> bool:
    """Outputs of ``x`` into ``values`` and their sigma-point standard deviations into ``stds``
    (module docstring); ``e``, ``L``, ``X``, ``rows``: work arrays (N_E,), (n, n), (2n+1, N_X),
    (2n+1, N_ROW) with n = N_OUT_E. False when the covariance block is not positive
    semi-definite (the stds are then those of its Cholesky attempt with negative pivots as 0)."""
    n = N_OUT_E
    q_ref = x[IQ:IQ + 4].copy()
    good = cholesky_lower(P[:n, :n], L)
    if not good:  # clip: a semi-definite block (a state the measurements pin exactly)
        L[:, :] = 0.0
        for i in range(n):
            L[i, i] = math.sqrt(max(P[i, i], 0.0))
    to_error(x, q_ref, e)
    X[0, :] = x
    s = math.sqrt(n)
    for j in range(n):
        for k, sign in ((1 + j, 1.0), (1 + n + j, -1.0)):
            e2 = e.copy()
            for i in range(n):
                e2[i] += sign * s * L[i, j]
            from_error(e2, q_ref, X[k])
    output_rows(X, z_c, rows)
    for c in range(N_ROW):
        values[c] = rows[0, c]
        acc = 0.0
        for k in range(1, 2 * n + 1):
            d = rows[k, c] - rows[0, c]
            if c == I_AZIMUTH:
                d = (d + math.pi) % (2.0 * math.pi) - math.pi
            acc += d * d
        stds[c] = math.sqrt(acc / (2 * n))
    return good


def spatial_estimate(x: Array, P: Array, t: float, z_c: float, *, nis: Mapping[str, float], accepted: bool,
                     source: str) -> SpatialEstimate:
    """The estimate of nominal state ``x`` (N_X,) with error covariance ``P`` (N_E, N_E)."""
    x = np.ascontiguousarray(x, dtype=float)
    P = np.ascontiguousarray(P, dtype=float)
    n = N_OUT_E
    vals, sd = np.empty(N_ROW), np.empty(N_ROW)
    moments(x, P, float(z_c), np.empty(P.shape[0]), np.empty((n, n)), np.empty((2 * n + 1, N_X)),
            np.empty((2 * n + 1, N_ROW)), vals, sd)
    values = dict(zip(ROW_NAMES, vals.tolist(), strict=True))
    stds = dict(zip(ROW_NAMES, sd.tolist(), strict=True))
    c = np.empty((3, 3))
    rotation(x[IQ:IQ + 4], c)
    r_enu_s = _E_TO_ENU @ c @ S_FLU  # ENU from S
    att_s = S_FLU @ P[0:3, 0:3] @ S_FLU
    pose = np.diag([UNOBSERVED_VARIANCE, UNOBSERVED_VARIANCE, 0.0, 0.0, 0.0, 0.0])
    pose[2, 2] = P[IH - 1, IH - 1]
    pose[3:, 3:] = r_enu_s @ att_s @ r_enu_s.T
    i_w, i_v = IW - 1, IV - 1  # error indices of the rates and the air velocity
    idx = [i_v, i_v + 1, i_v + 2, i_w, i_w + 1, i_w + 2]
    twist = _FLIP6 @ P[np.ix_(idx, idx)] @ _FLIP6
    qx, qy, qz, qw = float(x[IQ + 1]), -float(x[IQ + 2]), -float(x[IQ + 3]), float(x[IQ])
    norm = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    return SpatialEstimate(t=float(t), values=values, stds=stds,
                           orientation=(qx / norm, qy / norm, qz / norm, qw / norm),
                           pose_covariance=tuple(pose.ravel().tolist()),
                           twist_covariance=tuple(twist.ravel().tolist()),
                           nis=dict(nis), accepted=bool(accepted), source=source)
