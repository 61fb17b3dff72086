"""The 3-D filter sample by sample, behind the API the live node calls (as :class:`DescentEstimator`).

:class:`LiveEstimator3D` runs :class:`.estimator.Estimator3D` on one sample at a time and adds
what a live input needs, with the planar filter's rules and reasons (docs/estimator3d.md "Live"):

* the sample checks of :mod:`..estimation.sensors` (``non_finite``, ``bad_covariance``,
  ``absurd_value``, ``saturated``) and the pressure-spike test of :mod:`..sensors.spikes`;
* stamps: an IMU sample not after the filter time is ``out_of_order`` (``duplicate_stamp`` at
  the same stamp); :class:`..intake.stamps.StampGuard` refuses a lone wild stamp and resets on
  a confirmed backwards jump; a gap above ``limits.max_gap_s`` resets (``time_gap``) and the
  sample re-initialises the filter;
* the still state of :mod:`..sensors.still_monitor` (a store on the pad, on the ground, hanging from a
  crane): while :class:`~..sensors.still_monitor.StillMonitor` holds, no descent filter runs, the
  estimates are those of the store at rest (``source`` ``still``: zero velocity and rates, the
  accelerometer's attitude, the altitude of the window's pressure), the samples count as
  ``still``; the first sample that breaks it starts the filter, with the still stretch's mean rate
  as the initial gyro bias and its sensor noise in place of the configured one
  (:mod:`..estimation.still_calibration`, ``health()["calibration"]``);
* IMU samples before the first pressure are ``before_init`` (the filter starts from the pressure
  altitude); a non-finite state resets (``non_finite_state``), a step that raises a numerical
  error too (``numerical_failure``);
* the per-sample sensor variances: the sample's covariance (mean of its diagonal) when given, else
  ``accel.noise_std`` / ``gyro.noise_std`` / ``baro.noise_std`` of the estimator configuration.

The accelerometer and gyro are fused as one 6-vector: health reports the sensors ``imu`` (NIS of
6 dof) and ``baro``. Every estimate is finite: :meth:`process_imu` / :meth:`process_baro` return
None for a refused sample.
"""

from __future__ import annotations

import math
from collections.abc import Collection
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.errors import ConfigError
from parachute_ros.core.estimation.config import EstimatorConfig
from parachute_ros.core.estimation.health import Health
from parachute_ros.core.estimation.sensors import SampleRejectedError, baro_measurement, check_imu
from parachute_ros.core.estimation.still import VELOCITY_STD_MPS
from parachute_ros.core.estimation.still_calibration import initial_report, release_calibration
from parachute_ros.core.estimation3d.config import Config3D, canopy_offset
from parachute_ros.core.estimation3d.estimator import NUMERICAL_FAILURES, Estimator3D
from parachute_ros.core.estimation3d.spatial_estimate import SpatialEstimate, spatial_estimate
from parachute_ros.core.estimation3d.state import ERROR_NAMES, IBG, IQ, IV, IW, N_E
from parachute_ros.core.intake.stamps import StampGuard
from parachute_ros.core.model.system import System
from parachute_ros.core.sensors.samples import BaroSample, ImuSample
from parachute_ros.core.sensors.spikes import SpikeDetector
from parachute_ros.core.sensors.still_monitor import StillMonitor

Array = NDArray[np.float64]
SENSORS = ("imu", "baro")
STILL_RATE_STD_RPS = 0.01  # std of the zero rates reported while still, rad/s (below the still tolerance)


@dataclass(frozen=True)
class ErrorLayout:
    """Names of the error state the covariance is over (:data:`.state.ERROR_NAMES`)."""

    names: tuple[str, ...] = ERROR_NAMES

    @property
    def n(self) -> int:
        return len(self.names)


class LiveEstimator3D:
    """The 3-D quaternion UKF per sample; ``cfg`` gives the sample checks, sensor noise, limits."""

    def __init__(self, system: System, cfg: EstimatorConfig, cfg3d: Config3D | None = None, *,
                 user_noise: Collection[str] = ()) -> None:
        """``user_noise``: the noise parameters the user gave (kept at the release of a still
        store, :mod:`..estimation.still_calibration`)."""
        if cfg.mode != "imu_baro":
            raise ConfigError(f"mode: the 3-D filter fuses the IMU and the barometer (imu_baro), got {cfg.mode!r}")
        self.cfg = cfg
        self.system = system
        self.filter = Estimator3D(system, cfg3d, keep_nis=False)
        self.z_c = canopy_offset(self.filter.model)
        self.layout = ErrorLayout()
        self._health = Health(window=cfg.health.nis_window, band_probability=cfg.health.band_probability,
                              sensors=SENSORS)
        self.spikes = SpikeDetector(threshold_pa=cfg.baro.spike_pa)
        self.still = StillMonitor(enabled=cfg.still.enabled, use_imu=True, use_baro=True,
                                  calibrate=cfg.still.calibrate != "off")
        self.calibration: dict[str, Any] = initial_report(cfg, still_state=self.still.enabled)  # at the release
        self.user_noise = frozenset(user_noise)
        self._message_cov = {"accel": False, "gyro": False, "baro": False}  # the last message gave one
        self._still_imu: Array | None = None  # specific force of the last still IMU sample (sensor axes, m/s^2)
        self._was_still = False
        self._stamps = StampGuard()
        self._resets_seen = 0  # Estimator3D's own count of non-finite states

    # ---- the API of the node -------------------------------------------------------------
    @property
    def initialized(self) -> bool:
        return self.filter.ready

    @property
    def t(self) -> float:
        """Filter time, s (-inf before the first estimate)."""
        return self.filter.t if self.filter.ready else -math.inf

    @property
    def x(self) -> Array:
        """The error state's estimate over :attr:`layout` (attitude error 0 after each step)."""
        e = np.zeros(N_E)
        e[3:] = self.filter.x[IQ + 4:]
        return e

    @property
    def P(self) -> Array:
        return np.array(self.filter.P, dtype=float)

    def process_imu(self, sample: ImuSample) -> SpatialEstimate | None:
        h = self._health
        h.samples["imu"] += 1
        try:
            c = check_imu(sample, self.cfg)
        except SampleRejectedError as r:
            self._refuse("imu", r.reason)
            return None
        t = float(sample.t)
        self._message_cov["accel"], self._message_cov["gyro"] = c.accel_cov is not None, c.gyro_cov is not None
        if self.still.update_imu(t, c.accel, c.gyro):
            self._still_imu = c.accel
            return self._hold_still("imu", t)
        self._released()
        if (reason := self._stamp_reason("imu", t)) is not None:
            self._refuse("imu", reason)
            return None
        if not self.filter.ready and self.filter.pressure is None:
            self._refuse("imu", "before_init")
            return None
        f = self.filter
        initializing = not f.ready
        var_a = _variance(c.accel_cov, self.cfg.accel.noise_std)
        var_g = _variance(c.gyro_cov, self.cfg.gyro.noise_std)
        f.last_nis["imu"] = math.nan
        gated_before = f.counts.gated["imu"]
        try:
            taken = f.imu(t, c.accel, c.gyro, var_a, var_g)
        except NUMERICAL_FAILURES:
            self.reset("numerical_failure")
            return None
        if not taken:
            self._refuse("imu", "out_of_order")
            return None
        if self._lost_state():
            return None
        if initializing:
            h.initializations += 1
            self._bias_from_still()
            h.last_stamp = t
            return spatial_estimate(f.x, f.P, t, self.z_c, nis={}, accepted=True, source="init")
        nis = f.last_nis["imu"]
        ok = f.counts.gated["imu"] == gated_before
        h.sensors["imu"].record(nis if math.isfinite(nis) else None, accepted=ok)
        h.last_stamp = t
        return spatial_estimate(f.x, f.P, t, self.z_c, nis={"imu": nis} if math.isfinite(nis) else {},
                                accepted=ok, source="imu")

    def process_baro(self, sample: BaroSample) -> SpatialEstimate | None:
        h = self._health
        h.samples["baro"] += 1
        try:
            meas = baro_measurement(sample, self.cfg)
        except SampleRejectedError as r:
            self._refuse("baro", r.reason)
            return None
        t, p = float(sample.t), float(meas.z[0])
        if self.spikes.check(t, p):
            self._refuse("baro", "pressure_spike")
            return None
        self._message_cov["baro"] = bool(sample.variance_pa2)
        if self.still.update_baro(t, p):
            self.filter.pressure = p
            return self._hold_still("baro", t)
        if self._released():
            meas = baro_measurement(sample, self.cfg)
        if (reason := self._stamp_reason("baro", t)) is not None:
            self._refuse("baro", reason)
            return None
        f = self.filter
        if not f.ready:
            f.baro(t, p, float(meas.R[0, 0]))  # remembered: the next IMU sample initialises from it
            self._refuse("baro", "before_init")
            return None
        gated_before = f.counts.gated["baro"]
        try:
            f.baro(t, p, float(meas.R[0, 0]))
        except NUMERICAL_FAILURES:
            self.reset("numerical_failure")
            return None
        if self._lost_state():
            return None
        nis = f.last_nis["baro"]
        ok = f.counts.gated["baro"] == gated_before
        h.sensors["baro"].record(nis if math.isfinite(nis) else None, accepted=ok)
        return spatial_estimate(f.x, f.P, f.t, self.z_c, nis={"baro": nis} if math.isfinite(nis) else {},
                                accepted=ok, source="baro")

    def reset(self, reason: str) -> None:
        """Forget the state; the next samples initialise it again (the last pressure is kept)."""
        self._health.resets[reason] += 1
        self._health.clear_gating()
        self.filter.t = math.nan

    def health(self) -> dict[str, Any]:
        """Counts by sensor and reason, NIS statistics, resets (as ``DescentEstimator.health``)."""
        out = self._health.as_dict(initialized=self.initialized)
        out["mode"] = "still" if self.still.still else "descent" if self.initialized else "waiting"
        out["still_entries"] = self.still.entries
        out["model_failures"] = self.filter.counts.model_failures
        out["calibration"] = dict(self.calibration)
        return out

    # ---- internals -----------------------------------------------------------------------
    def _released(self) -> bool:
        """After a sample that ended a still stretch: its calibration applied; whether the
        configuration changed."""
        cal = self.still.released
        if cal is None:
            return False
        bias = self.still.gyro_bias()  # as _bias_from_still takes it
        cfg, self.calibration = release_calibration(
            cal, self.cfg, sensors=("accel", "gyro", "baro"), user_noise=self.user_noise,
            message_covariance=self._message_cov,
            gyro_bias=None if bias is None else ([float(v) for v in bias[0]], bias[1]))
        changed = cfg is not self.cfg
        self.cfg = cfg
        return changed

    def _hold_still(self, kind: str, t: float) -> SpatialEstimate | None:
        """The estimate of a still sample (module docstring); no descent filter is kept."""
        self._health.sensors[kind].record(None, accepted=False, reason="still")
        self._health.last_stamp = t
        self._was_still = True
        f = self.filter
        if self._still_imu is None:  # a still pressure before any IMU sample: nothing to report yet
            f.t = math.nan
            return None
        accel = self._still_imu
        f.initialize(t, accel, np.zeros(3), float(self.still.pressure()))
        x, P = f.x.copy(), f.P.copy()
        f.t = math.nan  # the descent filter starts at the release
        x[IW:IW + 3] = 0.0
        x[IV:IV + 3] = 0.0
        for i in range(IW - 1, IW + 2):
            P[i, i] = STILL_RATE_STD_RPS**2
        for i in range(IV - 1, IV + 2):
            P[i, i] = VELOCITY_STD_MPS**2
        return spatial_estimate(x, P, t, self.z_c, nis={}, accepted=True, source="still")

    def _bias_from_still(self) -> None:
        """A filter started right after a still stretch takes its mean rate as the gyro bias."""
        if not self._was_still:
            return
        self._was_still = False
        bias = self.still.gyro_bias()
        if bias is None:
            return
        mean, std = bias
        f = self.filter
        f.x[IBG:IBG + 3] = mean
        for i in range(IBG - 1, IBG + 2):
            f.P[i, :] = 0.0
            f.P[:, i] = 0.0
            f.P[i, i] = max(std, 1e-6) ** 2

    def _refuse(self, kind: str, reason: str) -> None:
        self._health.reject_sample(kind, reason)
        self._health.sensors[kind].record(None, accepted=False, reason=reason)
        return None

    def _stamp_reason(self, kind: str, t: float) -> str | None:
        """Why a sample stamped ``t`` (s) must not be used, or None; resets on a jump or a gap."""
        if not self.filter.ready:
            self._stamps.clear()
            return None
        max_gap = self.cfg.limits.max_gap_s
        if (verdict := self._stamps.intercept(self, kind, t, max_gap)) is not None:
            return verdict
        if not self.filter.ready:
            return None  # reset by the guard: this sample starts the new time base
        dt = t - self.filter.t
        if kind == "imu" and dt == 0.0:
            return "duplicate_stamp"
        if dt < -max_gap:
            return "out_of_order"
        if dt > max_gap:
            self.reset("time_gap")
        return None

    def _lost_state(self) -> bool:
        """The filter found its state non-finite (Estimator3D reset itself): count it."""
        resets = self.filter.counts.resets
        if resets == self._resets_seen:
            return False
        self._resets_seen = resets
        self._health.resets["non_finite_state"] += 1
        self._health.clear_gating()
        return True


def _variance(cov: Array | None, fallback_std: float) -> float:
    """Isotropic variance of a 3x3 covariance (mean of its diagonal), or ``fallback_std**2``."""
    if cov is None:
        return float(fallback_std) ** 2
    return float(np.mean(np.diag(cov)))
