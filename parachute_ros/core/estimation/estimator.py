"""DescentEstimator: the robust UKF around the pitch-plane model (the API the ROS node calls).

Per sample: check it (reasons counted, never raises), check its stamp (``out_of_order``,
``duplicate_stamp``; a gap above ``limits.max_gap_s`` resets), predict to the stamp, then update
sensor by sensor (accelerometer, gyro, orientation of an IMU sample; pressure of a baro sample),
each gated by its NIS against the chi-square quantile ``gating.probability``. After every step P
is symmetrised and, if its Cholesky factorisation fails, repaired by eigenvalue clipping
(counted). A non-finite or absurd state, or a numerical failure, resets the filter (counted with
its reason); it re-initialises from the next samples. Nothing non-finite is ever returned.
A still store (:mod:`.still`) runs no filter; at its release the sensor noise of the still stretch
replaces the configured one (:mod:`.still_calibration`, ``health()["calibration"]``).
"""

from __future__ import annotations

import math
from collections.abc import Collection
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.errors import ConfigError, ParachuteError
from parachute_ros.core.estimation import kernel, steps
from parachute_ros.core.estimation.budget import ProcessNoise
from parachute_ros.core.estimation.compiled import Backend, CompiledUKF
from parachute_ros.core.estimation.config import EstimatorConfig
from parachute_ros.core.estimation.consistency import chi2_gate
from parachute_ros.core.estimation.health import DIMENSIONS, Health
from parachute_ros.core.estimation.initialize import InitialData, initial_state
from parachute_ros.core.estimation.kernel import SENSOR_CODES, Array
from parachute_ros.core.estimation.outputs import Estimate, is_finite, make_estimate
from parachute_ros.core.estimation.sensors import (
    Measurement,
    SampleRejectedError,
    SensorFrames,
    baro_measurement,
    imu_measurements,
)
from parachute_ros.core.estimation.state import StateLayout
from parachute_ros.core.estimation.still import hold_still
from parachute_ros.core.estimation.still_calibration import initial_report, release_calibration
from parachute_ros.core.intake.stamps import StampGuard
from parachute_ros.core.model import atmosphere
from parachute_ros.core.model.apparent_mass import CONSTANT_PRESETS, ConstantApparentMass
from parachute_ros.core.model.dynamics import ModelParams
from parachute_ros.core.model.kernel import OK
from parachute_ros.core.model.kinematics import R_S_FROM_B, imu_point_body, sensor_from_body
from parachute_ros.core.model.system import System
from parachute_ros.core.sensors.samples import BaroSample, ImuSample
from parachute_ros.core.sensors.spikes import SpikeDetector
from parachute_ros.core.sensors.still_monitor import StillMonitor

MAX_SPEED_MPS = 400.0  # a state faster than this is not a descent under a canopy: reset (state_out_of_range)
IMU_WINDOW_S = 0.5  # an IMU sample at most this old seeds theta and q at initialisation, s

# reset reason of a failed compiled step (others: numerical_failure, as the exceptions)
_FAILURES = {steps.NON_FINITE: "non_finite_state", steps.OUT_OF_RANGE: "state_out_of_range",
             steps.LOCKOUT: "gating_lockout_{sensor}"}


def filter_system(system: System, cfg: EstimatorConfig) -> System:
    """The system with the apparent-mass model the filter uses (``model.apparent_mass``)."""
    choice = cfg.model.apparent_mass
    if choice == "system":
        return system
    k55 = system.apparent_mass.reference_coefficients()[2]
    if choice == "constant":
        k11, k33 = cfg.model.k11, cfg.model.k33
    else:
        k11, k33, _ = CONSTANT_PRESETS[choice]
    return replace(system, apparent_mass=ConstantApparentMass(k11=k11, k33=k33, k55=k55,
                                                              label=choice))


def _check_lag_step(cfg: EstimatorConfig, tau_s: float) -> None:
    """Refuse a substep for which the Pade lag states of time lag ``tau_s`` (s) are unstable
    under the integrator (:data:`.kernel.LAG_STEP_LIMIT`): the filter would diverge."""
    m = cfg.model
    if tau_s <= 0.0:
        return
    h_max = kernel.LAG_STEP_LIMIT[(m.pade_order, m.integrator)] * tau_s
    if m.max_step_s > h_max:
        raise ConfigError(
            f"model.max_step_s: {m.max_step_s:g} s is above the largest stable substep "
            f"{h_max:.4g} s of the order-{m.pade_order} Pade lag with tau = {tau_s:g} s under "
            f"{m.integrator}; lower it (or model.pade_order, or use rk4)")


class DescentEstimator:
    def __init__(self, system: System, cfg: EstimatorConfig, *, backend: str = "compiled",
                 user_noise: Collection[str] = ()) -> None:
        """``backend``: compiled (the filter) or reference (the filterpy test oracle);
        ``user_noise``: the noise parameters (``accel.noise_std``, ...) the user gave, which the
        still stretch's calibration does not replace (:mod:`.still_calibration`)."""
        self.cfg = cfg
        self.user_noise = frozenset(user_noise)
        self._message_cov = {"accel": False, "gyro": False, "baro": False}  # the last message gave one
        self.system = filter_system(system, cfg)
        mode = cfg.mode
        self.use_imu = mode in ("imu_baro", "imu_only")
        self.use_baro = mode in ("imu_baro", "baro_only")
        tau = system.time_lag_s if cfg.model.time_lag == "pade" else 0.0
        _check_lag_step(cfg, tau)
        self.layout = StateLayout.build(imu=self.use_imu, baro=self.use_baro,
                                        drag_scale=cfg.model.estimate_drag_scale,
                                        lag=tau > 0.0,
                                        disturbance=cfg.model.disturbance_states,
                                        apparent_mass=cfg.model.estimate_apparent_mass
                                        and cfg.model.apparent_mass != "system",
                                        gyro_scale=cfg.model.consider_gyro_scale,
                                        wind_up=cfg.model.vertical_wind,
                                        lag_order=cfg.model.pade_order)
        params = ModelParams.from_system(self.system)
        self.z_c = params.z_c  # m, canopy reference point on the body z axis
        self.imu_point = imu_point_body(system)
        r_sb = sensor_from_body(system)
        self.frames = SensorFrames(r_sb=r_sb, r_s_from_sensor=R_S_FROM_B @ r_sb.T)
        noise = ProcessNoise(cfg, self.layout, system=self.system, tau_s=tau)
        #: stationary std of (dist_u m/s^2, dist_w m/s^2, dist_q rad/s^2), see :mod:`.budget`
        self.disturbance_std = noise.disturbance_std
        data = kernel.pack_filter(params, self.layout, self.imu_point, tau_s=tau,
                                  integrator=cfg.model.integrator, wind_tau_s=cfg.wind.tau_s)
        #: the compiled filter; its model (propagate, measure) also serves the initialisation
        self.model = CompiledUKF(data, qdiag=noise.qdiag, max_step_s=cfg.model.max_step_s)
        self.backend: Backend = self.model
        if backend == "reference":
            from parachute_ros.core.estimation.reference import ReferenceUKF
            self.backend = ReferenceUKF(self.model)
        elif backend != "compiled":
            raise ValueError(f"backend: got {backend!r}; allowed: compiled, reference")
        self._health = Health(window=cfg.health.nis_window,
                             band_probability=cfg.health.band_probability)
        self.initialized = False
        self.t = -math.inf
        self._last = {"imu": -math.inf, "baro": -math.inf}
        self._latest_imu: tuple[float, list[Measurement]] | None = None
        self._latest_baro: tuple[float, Measurement] | None = None
        self.spikes = SpikeDetector(threshold_pa=cfg.baro.spike_pa)  # pressure_spike refusals
        self.still = StillMonitor(enabled=cfg.still.enabled, use_imu=self.use_imu, use_baro=self.use_baro,
                                  calibrate=cfg.still.calibrate != "off")
        self.calibration: dict[str, Any] = initial_report(cfg, still_state=self.still.enabled)  # at the release
        self._distrust = ""  # sensor locked out last: not used to seed the next initialisation
        self._stamps = StampGuard()  # wild stamps refused, backwards jumps reset (intake/stamps.py)
        gating = cfg.gating.enabled
        self._gates = np.array([chi2_gate(DIMENSIONS[s], cfg.gating.probability)
                                if gating else math.inf for s in SENSOR_CODES])  # by code
        self._limits = np.array([MAX_SPEED_MPS, atmosphere.H_MIN_M,
                                 atmosphere.H_MAX_M, 1e-12, cfg.limits.max_gap_s])  # steps.L_*

    # ---- public API ----------------------------------------------------------------------
    def process_imu(self, sample: ImuSample) -> Estimate | None:
        self._health.samples["imu"] += 1
        if not self.use_imu:
            self._health.reject_sample("imu", "mode")
            return None
        try:
            meas = imu_measurements(sample, self.frames, self.cfg)
        except SampleRejectedError as r:
            self._reject_all("imu", ("accel", "gyro"), r.reason)
            return None
        self._message_cov["accel"] = sample.accel_cov is not None and any(sample.accel_cov)
        self._message_cov["gyro"] = sample.gyro_cov is not None and any(sample.gyro_cov)
        if self.still.update_imu(float(sample.t), np.asarray(sample.accel), np.asarray(sample.gyro)):
            return hold_still(self, "imu", float(sample.t), meas)
        if self._released():
            meas = imu_measurements(sample, self.frames, self.cfg)
        return self._process("imu", float(sample.t), meas)

    def process_baro(self, sample: BaroSample) -> Estimate | None:
        self._health.samples["baro"] += 1
        if not self.use_baro:
            self._health.reject_sample("baro", "mode")
            return None
        try:
            meas = [baro_measurement(sample, self.cfg)]
        except SampleRejectedError as r:
            self._reject_all("baro", ("baro",), r.reason)
            return None
        if self.spikes.check(float(sample.t), float(sample.pressure_pa)):
            self._reject_all("baro", ("baro",), "pressure_spike")
            return None
        self._message_cov["baro"] = bool(sample.variance_pa2)
        if self.still.update_baro(float(sample.t), float(sample.pressure_pa)):
            return hold_still(self, "baro", float(sample.t), meas)
        if self._released():
            meas = [baro_measurement(sample, self.cfg)]
        return self._process("baro", float(sample.t), meas)

    def refuse_spike(self) -> None:
        """Count a barometer sample the offline run's spike scan refused (as process_baro would)."""
        self._health.samples["baro"] += 1
        self._reject_all("baro", ("baro",), "pressure_spike")

    def reset(self, reason: str) -> None:
        """Forget the state; the next samples initialise it again."""
        self._health.resets[reason] += 1
        self._health.clear_gating()  # a lockout restarts its count: one reset per burst
        # after a lockout the sensor is not trusted to seed the state: the burst goes on
        self._distrust = reason.removeprefix("gating_lockout_") if reason.startswith("gating_lockout_") else ""
        self.initialized = False
        self._latest_imu = None
        self._latest_baro = None

    def health(self) -> dict[str, Any]:
        """Counts by sensor and reason, NIS statistics, resets, repairs, last stamp."""
        h = self._health.as_dict(initialized=self.initialized)
        h["mode"] = "still" if self.still.still else "descent" if self.initialized else "waiting"
        h["still_entries"] = self.still.entries
        h["calibration"] = dict(self.calibration)
        return h

    @property
    def x(self) -> Array:
        return np.array(self.backend.x, dtype=float)

    @property
    def P(self) -> Array:
        return np.array(self.backend.P, dtype=float)

    # ---- internals -------------------------------------------------------------------------
    def _released(self) -> bool:
        """After a sample that ended a still stretch: its calibration applied (module docstring);
        whether the configuration changed."""
        cal = self.still.released
        if cal is None:
            return False
        sensors = [s for s, on in (("accel", self.use_imu), ("gyro", self.use_imu), ("baro", self.use_baro)) if on]
        bias = self.still.gyro_bias() if self.layout.has("gyro_bias") else None  # as _try_initialize takes it
        pitch = None if bias is None else (float((self.frames.r_sb.T @ bias[0])[1]), bias[1])
        cfg, self.calibration = release_calibration(cal, self.cfg, sensors=sensors, user_noise=self.user_noise,
                                                    message_covariance=self._message_cov, gyro_bias=pitch)
        changed = cfg is not self.cfg
        self.cfg = cfg
        return changed

    def _reject_all(self, kind: str, sensors: tuple[str, ...], reason: str) -> None:
        self._health.reject_sample(kind, reason)
        for s in sensors:
            self._health.sensors[s].record(None, accepted=False, reason=reason)

    def _process(self, kind: str, t: float, meas: list[Measurement]) -> Estimate | None:
        if (jump := self._stamps.intercept(self, kind, t, self.cfg.limits.max_gap_s)) is not None:
            self._reject_all(kind, tuple(m.sensor for m in meas), jump)
            return None
        if t <= self._last[kind] and self.initialized:
            reason = "duplicate_stamp" if t == self._last[kind] else "out_of_order"
            self._reject_all(kind, tuple(m.sensor for m in meas), reason)
            return None
        if self.initialized and t < self.t:
            self._reject_all(kind, tuple(m.sensor for m in meas), "out_of_order")
            return None
        if self.initialized and t - self.t > self.cfg.limits.max_gap_s:
            self.reset("time_gap")
        if not self.initialized:
            return self._try_initialize(kind, t, meas)
        self._last[kind] = t
        self._health.last_stamp = t
        with np.errstate(all="ignore"):
            try:
                return self._step(kind, t, meas)
            except (ParachuteError, np.linalg.LinAlgError, FloatingPointError, ValueError):
                self.reset("numerical_failure")
                return None
            except Exception as err:  # anything else (a bug): never leave a half-updated state
                self.reset(f"exception_{type(err).__name__}")
                return None

    def _step(self, kind: str, t: float, meas: list[Measurement]) -> Estimate | None:
        """One sample through the backend's step (predict, gated updates, see :mod:`.steps`)."""
        health = [self._health.sensors[m.sensor] for m in meas]
        res = self.backend.step(t - self.t, meas, self.gate())
        self.t = t  # (a failed step resets the filter: t matters no more)
        self._health.repairs += res.repairs
        nis: dict[str, float] = {}
        accepted = True
        for i, m in enumerate(meas):
            outcome = int(res.outcome[i])
            if outcome == steps.NOT_REACHED:
                continue
            value = float(res.nis[i])
            if outcome == steps.NON_FINITE_INNOVATION:
                health[i].record(None, accepted=False, reason="non_finite_innovation")
            else:
                nis[m.sensor] = value
                health[i].record(value, accepted=outcome == steps.ACCEPTED)
            accepted = accepted and outcome == steps.ACCEPTED
        if res.status != OK:
            stage = meas[res.stage].sensor if res.stage >= 0 else ""
            self.reset(_FAILURES.get(res.status, "numerical_failure").format(sensor=stage))
            return None
        return self._output(t, nis, accepted, kind)

    def gate(self) -> steps.Gate:
        """The gate of the next compiled step (counts of gated measurements in a row so far)."""
        return steps.Gate(self._gates, self.consecutive_gated(),
                          self.cfg.gating.max_consecutive_rejections, self._limits)

    def consecutive_gated(self) -> NDArray[np.int64]:
        """Gated measurements in a row, by sensor code (kernel.SENSOR_CODES)."""
        return np.array([self._health.sensors[s].consecutive_gated for s in SENSOR_CODES],
                        dtype=np.int64)

    def _output(self, t: float, nis: dict[str, float], accepted: bool,
                source: str) -> Estimate | None:
        est = make_estimate(t, self.backend.x, self.backend.P, self.layout, self.z_c, nis=nis,
                            accepted=accepted, source=source)
        if not is_finite(est):
            self.reset("non_finite_output")
            return None
        return est

    def _try_initialize(self, kind: str, t: float, meas: list[Measurement]) -> Estimate | None:
        """Initialise from a baro sample and the latest IMU sample (mode imu_baro: whichever of
        the two comes second within ``IMU_WINDOW_S``; baro_only: the first baro sample;
        imu_only: the first IMU sample)."""
        window = IMU_WINDOW_S
        if kind == "imu":
            self._latest_imu = (t, meas)
            for m in meas:
                self._health.sensors[m.sensor].record(None, accepted=False, reason="before_init")
            if self.use_baro and (self._latest_baro is None or t - self._latest_baro[0] > window):
                return None
            baro = None if self._latest_baro is None else self._latest_baro[1]
        else:
            baro = meas[0]
            imu_recent = self._latest_imu is not None and t - self._latest_imu[0] <= window
            if self.use_imu and not imu_recent:
                self._latest_baro = (t, baro)  # wait for an IMU sample to seed theta and q
                self._health.sensors["baro"].record(None, accepted=False, reason="before_init")
                return None
        imu = self._latest_imu
        accel = gyro = None
        gyro_var = 0.0
        if imu is not None and abs(t - imu[0]) <= window:
            im = {m.sensor: m for m in imu[1] if m.sensor != self._distrust}
            if "accel" in im:
                accel = im["accel"].z
            if "gyro" in im:
                gyro = float(im["gyro"].z[0])
                gyro_var = float(im["gyro"].R[0, 0])
        data = InitialData(pressure_pa=None if baro is None else float(baro.z[0]),
                           pressure_var=0.0 if baro is None else float(baro.R[0, 0]),
                           accel_body=accel, gyro_body=gyro, gyro_var=gyro_var)
        still_bias = self.still.gyro_bias() if self.layout.has("gyro_bias") else None
        cfg = self.cfg if still_bias is None else self.cfg.with_updates(
            {"initial.gyro_bias_std": min(max(still_bias[1], 1e-6), 1.0)})
        model = (lambda xs: self.model.measure(xs, "accel")) if self.use_imu else None
        x, P = initial_state(self.system, self.layout, cfg, data, self.imu_point, self.z_c, model,
                             disturbance_std=self.disturbance_std)
        if still_bias is not None:  # the still stretch's mean rate: the bias (still_monitor.py)
            b = float((self.frames.r_sb.T @ still_bias[0])[1])
            x[self.layout.index("gyro_bias")] = b
            x[self.layout.q] -= b
        self.backend.x, self.backend.P = x, P
        self.t = t
        self._last = {"imu": -math.inf, "baro": -math.inf}
        self._last[kind] = t
        if kind == "imu" and self._latest_baro is not None:
            self._last["baro"] = self._latest_baro[0]
        self.initialized = True
        self._distrust = ""
        self._latest_baro = None
        self._health.initializations += 1
        self._health.last_stamp = t
        if kind == "baro":
            self._health.sensors["baro"].record(None, accepted=True)
        return self._output(t, {}, True, "init")
