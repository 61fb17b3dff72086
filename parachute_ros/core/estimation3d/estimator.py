"""The 3-D quaternion UKF over time-ordered IMU and barometer samples.

Initialisation (first IMU sample after the first pressure): attitude from the accelerometer's
specific force taken as the negative gravity of a quasi-steady descent (heading 0: it is not
observable without a heading sensor, and the axisymmetric model does not depend on it), rates
from the gyro, air velocity vertical at the system's terminal speed V0, altitude from the
pressure (standard atmosphere), biases 0. Each IMU sample is one predict + update (accelerometer
and gyro together); a pressure is fused at the state's time with the altitude extrapolated to its
stamp. A non-finite state is reset (counted) by the next initialisation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.estimation.consistency import chi2_gate
from parachute_ros.core.estimation3d import ukf
from parachute_ros.core.estimation3d.config import Config3D, filter_model
from parachute_ros.core.estimation3d.state import IAW, IBA, IBG, IBP, IH, IQ, IV, IW, IWUP, N_E, N_X, rotation
from parachute_ros.core.model import atmosphere
from parachute_ros.core.model.system import System

if TYPE_CHECKING:
    from parachute_ros.core.estimation3d.reference import ReferenceUKF

Array = NDArray[np.float64]


# what a compiled step raises on a state it cannot propagate (numba's division by zero once a
# diverged state has overflowed, the eigen-decomposition of a non-finite covariance): the runs
# (:mod:`.run`) and the live filter (:mod:`.live`, ``numerical_failure``) reset on it
NUMERICAL_FAILURES = (np.linalg.LinAlgError, ZeroDivisionError, FloatingPointError, ValueError)

@dataclass
class Counts:
    imu: int = 0
    baro: int = 0
    gated: dict[str, int] = field(default_factory=lambda: {"imu": 0, "baro": 0})
    model_failures: int = 0
    resets: int = 0


class Estimator3D:
    """One filter; ``reference=True`` runs the plain filterpy path (:mod:`.reference`)."""

    def __init__(self, system: System, cfg: Config3D | None = None, *, reference: bool = False,
                 keep_nis: bool = True) -> None:
        self.cfg = cfg or Config3D()
        self.system = system
        self.model = filter_model(system, self.cfg)
        self.ut = ukf.unscented(N_E, self.cfg.alpha, self.cfg.beta, self.cfg.kappa, self.cfg.floor)
        self.gate_imu = chi2_gate(6, self.cfg.gate_probability) if self.cfg.gate_probability > 0 else 0.0
        self.gate_baro = chi2_gate(1, self.cfg.gate_probability) if self.cfg.gate_probability > 0 else 0.0
        self.v0 = system.derived(altitude_m=1000.0).V0
        self.x = np.zeros(N_X)
        self.P = np.zeros((N_E, N_E))
        self.t = math.nan
        self.pressure: float | None = None
        self.counts = Counts()
        # every sample's NIS (offline); a live filter keeps only the last (``keep_nis=False``)
        self.nis: dict[str, list[float]] = {"imu": [], "baro": []}
        self.last_nis = {"imu": math.nan, "baro": math.nan}
        self._keep_nis = keep_nis
        self._ref: ReferenceUKF | None = None
        if reference:  # filterpy (and SciPy's statistics) only for the reference path
            from parachute_ros.core.estimation3d.reference import ReferenceUKF

            self._ref = ReferenceUKF(self.model, alpha=self.cfg.alpha, beta=self.cfg.beta, kappa=self.cfg.kappa,
                                     floor=self.cfg.floor)

    @property
    def reference(self) -> bool:
        return self._ref is not None

    @property
    def ready(self) -> bool:
        return math.isfinite(self.t)

    def initialize(self, t: float, accel: Array, gyro: Array, pressure: float) -> None:
        cfg, m = self.cfg, self.model
        f_b = m.r_sb.T @ np.asarray(accel, dtype=float)
        w_b = m.r_sb.T @ np.asarray(gyro, dtype=float)
        norm = float(np.linalg.norm(f_b))
        d = -f_b / norm if norm > 1e-3 else np.array([0.0, 0.0, 1.0])  # down in B
        axis = np.cross(d, [0.0, 0.0, 1.0])
        s, c = float(np.linalg.norm(axis)), float(d[2])
        ang = math.atan2(s, c)
        q = np.array([1.0, 0.0, 0.0, 0.0]) if s < 1e-12 else np.concatenate(
            [[math.cos(0.5 * ang)], math.sin(0.5 * ang) * axis / s])
        x = np.zeros(N_X)
        x[IQ:IQ + 4] = q
        x[IW:IW + 3] = w_b
        cm = np.empty((3, 3))
        rotation(q, cm)
        x[IV:IV + 3] = cm.T @ np.array([0.0, 0.0, self.v0])
        x[IH] = float(atmosphere.altitude_from_pressure(pressure)) + float(cm[2] @ m.r_imu)
        self.x = x
        sd = np.zeros(N_E)
        sd[0:2] = cfg.tilt_std
        sd[2] = cfg.yaw_std
        sd[IW - 1:IW + 2] = cfg.rate_std
        sd[IV - 1:IV + 2] = cfg.velocity_std
        dpdh = float(atmosphere.density_clamped(x[IH])) * self.system.gravity_mps2  # Pa/m
        sd[IH - 1] = math.hypot(cfg.baro_bias_std / dpdh, 1.0)
        sd[IWUP - 1] = cfg.wind_up_std
        sd[IAW - 1:IAW + 2] = cfg.gust_accel_std
        sd[IBG - 1:IBG + 2] = cfg.gyro_bias_std
        sd[IBA - 1:IBA + 2] = cfg.accel_bias_std
        sd[IBP - 1] = cfg.baro_bias_std
        P = np.diag(sd**2)
        # h_hat - h = b / (dp/dh) with dp/dh = -rho g: the altitude and offset errors correlate
        P[IH - 1, IBP - 1] = P[IBP - 1, IH - 1] = cfg.baro_bias_std**2 / dpdh
        self.P = P
        self.t = t

    def imu(self, t: float, accel: Array, gyro: Array, accel_var: float, gyro_var: float) -> bool:
        """Predict to t (s) and fuse one IMU sample (sensor axes, m/s^2 and rad/s)."""
        if not self.ready:
            if self.pressure is None:
                return False
            self.initialize(t, accel, gyro, self.pressure)
            return True
        dt = t - self.t
        if not dt > 0.0:
            return False
        z = np.concatenate([accel, gyro]).astype(float)
        R = np.diag([accel_var + self.cfg.accel_model_std**2] * 3 + [gyro_var] * 3)
        Q = self.cfg.process_noise(dt)
        if self._ref is not None:
            status, nis, ok = self._ref.imu_step(self.x, self.P, Q, dt, z, R, self.gate_imu)
        else:
            status, nis, ok = ukf.imu_step(self.model, self.ut, self.x, self.P, Q, dt,
                                           ukf.Measurement(z, R, self.gate_imu))
        self.t = t
        self.counts.imu += 1
        self.counts.model_failures += int(status != 0)
        self.counts.gated["imu"] += int(not ok)
        self.last_nis["imu"] = nis
        if self._keep_nis:
            self.nis["imu"].append(nis)
        self._check()
        return True

    def baro(self, t: float, pressure: float, variance: float) -> None:
        """Fuse one static pressure (Pa, variance Pa^2) stamped t (s)."""
        self.pressure = pressure
        if not self.ready:
            return
        dt = t - self.t
        if self._ref is not None:
            nis, ok = self._ref.baro_step(self.x, self.P, dt, pressure, variance, self.gate_baro)
        else:
            z, R = np.array([pressure], dtype=float), np.array([[variance]], dtype=float)
            nis, ok = ukf.baro_step(self.model, self.ut, self.x, self.P, dt, ukf.Measurement(z, R, self.gate_baro))
        self.counts.baro += 1
        self.counts.gated["baro"] += int(not ok)
        self.last_nis["baro"] = nis
        if self._keep_nis:
            self.nis["baro"].append(nis)
        self._check()

    def _check(self) -> None:
        if not (np.all(np.isfinite(self.x)) and np.all(np.isfinite(self.P))):
            self.counts.resets += 1
            self.t = math.nan
