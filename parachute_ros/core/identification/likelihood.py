"""Prediction-error criterion: parameters -> system -> the filter over the samples -> innovations.

The filter (:class:`~parachute_ros.core.estimation.DescentEstimator` through
:func:`~parachute_ros.core.evaluation.offline.run_offline`) runs with the identification
settings of :data:`FILTER_SETTINGS`: the system's own apparent mass and time lag (Pade states),
no learned drag or apparent-mass random walks and no vertical wind (they would absorb the
parameters: a steady wind moves the descent rate as CT0 does), a fixed
model-error budget (so that the noise does not depend on the parameters), no consider gyro
scale and no gating (a wrong start model must not have its data gated away or the filter reset).

Its per-sample NIS nu' S^-1 nu (accelerometer 2-D, gyro and barometer 1-D) give the criterion
J = sum NIS / 2, the innovations' Gaussian negative log-likelihood without the log det S term:
the compiled filter step reports the NIS but not S, and with the noise held fixed S is set by
the sensor noise (log det S varies little with the parameters; see the report of issue 19).
The pseudo-residuals e = sqrt(NIS) (|whitened innovation|, its norm for the accelerometer) have
sum e^2 = 2 J, for the minimiser (:mod:`.scoring`).

IMU samples are averaged in blocks (``decimate``; the command's default 16: 400 Hz -> 25 Hz) and
the barometer samples to about the same rate, with their noise covariances divided by the block
lengths: the pitch oscillation (periods of 2 s and more) is kept, the filter runs about 9 times
fewer steps. Dividing by the block length holds for white noise only; a static port's flow error
is correlated over tenths of a second (port_error.py of the 3-D filter finds sigma 45-158 Pa,
tau 0.2-0.6 s under the FIRM logs' drogues), so the mean of 16 samples keeps most of it. The
barometer's block-mean noise is therefore the larger of the divided one and the one measured on
the data (:func:`baro_block_std`: the Hadamard deviation at the block length, when the data reject
white noise); without that the
drogue of jackpot_launch_4 was fitted with 1.6 Pa against a measured 68 Pa (NIS 4.8e3 per
innovation) and its drag area came out 7.3 % off the barometer's descent rate.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.errors import ConfigError
from parachute_ros.core.estimation.config import EstimatorConfig
from parachute_ros.core.evaluation.offline import OfflineResult, run_offline
from parachute_ros.core.identification.parameters import MIN_TAU_S, PARAMETERS, SystemBuilder, system_with
from parachute_ros.core.model.system import System
from parachute_ros.core.sensors.series import BAROMETER, IMU, BaroColumns, ImuColumns, SampleSeries

Array = NDArray[np.float64]
SENSORS = ("accel", "gyro", "baro")
DIMENSION = {"accel": 2, "gyro": 1, "baro": 1}
FILTER_SETTINGS: dict[str, Any] = {
    "model.apparent_mass": "system", "model.time_lag": "pade",
    "model.estimate_drag_scale": False, "model.estimate_apparent_mass": False,
    "model.consider_gyro_scale": False, "disturbance.budget": "fixed", "gating.enabled": False,
    "model.vertical_wind": False,
}


def baro_factor(series: SampleSeries, factor: int) -> int:
    """Barometer samples averaged per step with IMU ``factor``: about the decimated IMU rate."""
    n_imu = int(np.count_nonzero(series.kind == IMU)) // max(factor, 1)
    n_baro = int(np.count_nonzero(series.kind == BAROMETER))
    return max(1, round(n_baro / n_imu)) if n_imu and factor > 1 else 1


def baro_block_std(series: SampleSeries, k: int, white_std: float) -> float:
    """Noise std (Pa) of the mean of ``k`` consecutive barometer samples of ``series``: the
    measured one when the data reject white noise of ``white_std`` (Pa, the block mean's std if
    the samples' noise were white), else ``white_std``.

    Measured: the Hadamard deviation of the n block means, sqrt(mean((y[i+2] - 2 y[i+1] +
    y[i])^2) / 6) (a linear pressure ramp, the steady descent, cancels in the second
    difference; white noise of std s gives s / sqrt(k)). For white noise this variance estimate
    has a relative standard error of sqrt(35 / (9 n)) (the second differences' squares and
    their correlation at lags 1 and 2); the measured value is taken when it exceeds
    ``white_std``^2 by more than three of those, so that a white-noise barometer keeps its
    nominal noise (and with fewer than 10 blocks, too few to tell)."""
    rows = series.index[series.kind == BAROMETER]
    p = series.baro.pressure_pa[rows]
    p = p[np.isfinite(p)]
    n = p.size // max(k, 1)
    if n < 10:
        return white_std
    y = p[:n * k].reshape(n, k).mean(axis=1)
    d = y[2:] - 2.0 * y[1:-1] + y[:-2]
    var = float(np.mean(d * d) / 6.0)
    threshold = white_std ** 2 * (1.0 + 3.0 * math.sqrt(35.0 / (9.0 * (n - 2))))
    return math.sqrt(var) if var > threshold else white_std


def _block_mean(a: Array, rows: NDArray[np.int64], k: int) -> Array:
    n = rows.size // k * k
    return np.asarray(a[rows[:n]].reshape(n // k, k, *a.shape[1:]).mean(axis=1))


def decimate(series: SampleSeries, factor: int) -> SampleSeries:
    """IMU samples averaged over blocks of ``factor`` consecutive samples (stamp, specific force,
    rate: means; covariances / factor; orientations dropped), barometer samples over blocks of
    :func:`baro_factor` (a given variance: the larger of it / that factor and
    :func:`baro_block_std` squared); merged in stamp order. ``factor`` 1 returns the series
    unchanged."""
    if factor < 1:
        raise ConfigError(f"decimate: factor must be >= 1, got {factor!r}")
    if factor == 1:
        return series
    kb = baro_factor(series, factor)
    rows = series.index[series.kind == IMU]
    imu = series.imu
    m = rows.size // factor
    if m == 0:
        return series
    cols = ImuColumns(t=_block_mean(imu.t, rows, factor), accel=_block_mean(imu.accel, rows, factor),
                      gyro=_block_mean(imu.gyro, rows, factor),
                      accel_cov=_block_mean(imu.accel_cov, rows, factor) / factor,
                      gyro_cov=_block_mean(imu.gyro_cov, rows, factor) / factor,
                      orientation=np.full((m, 4), np.nan),
                      orientation_cov=np.concatenate([np.full((m, 1), -1.0), np.zeros((m, 8))], 1))
    brows = series.index[series.kind == BAROMETER]
    b = series.baro
    var = _block_mean(b.variance_pa2, brows, kb) / kb
    given = var[var > 0.0]  # 0 (none given: the configured noise, identification_config) stays 0
    if kb > 1 and given.size:
        white = math.sqrt(float(np.median(given)))
        var = np.where(var > 0.0, np.maximum(var, baro_block_std(series, kb, white) ** 2), var)
    baro = BaroColumns(_block_mean(b.t, brows, kb), _block_mean(b.pressure_pa, brows, kb), var)
    return SampleSeries.in_stamp_order(cols, baro)


def identification_config(cfg: EstimatorConfig, *, decimation: int = 1, baro: int = 1,
                          baro_block: float = 0.0) -> EstimatorConfig:
    """``cfg`` with :data:`FILTER_SETTINGS`; default sensor noises scaled for the decimation
    (IMU ``decimation``, barometer ``baro`` samples per step; the barometer's at least
    ``baro_block``, Pa: :func:`baro_block_std`)."""
    updates = dict(FILTER_SETTINGS)
    if decimation > 1:
        s = 1.0 / math.sqrt(decimation)
        updates["accel.noise_std"] = max(cfg.accel.noise_std * s, 1e-6)
        updates["gyro.noise_std"] = max(cfg.gyro.noise_std * s, 1e-7)
    if baro > 1:
        updates["baro.noise_std"] = max(cfg.baro.noise_std / math.sqrt(baro), baro_block, 1e-3)
    return cfg.with_updates(updates)


def quiet_config(cfg: EstimatorConfig, health: Mapping[str, Any]) -> EstimatorConfig:
    """``cfg`` without the pressure-spike test and the still monitor when a run with ``cfg``
    (its ``health``) found no spike and no still sample in its series: both scan the raw samples
    in per-sample Python (:func:`parachute_ros.core.estimation.stream.run_series`; 40 % of a
    filter run over a 60 s drop decimated 16-fold), and a scan that refuses nothing and finds
    no still sample leaves every estimate and innovation of the run as it is without it (only
    ``health()['calibration']`` differs, which the criterion does not read). The scans read
    the samples and the configuration only, not the model: on the same series they decide
    the same for any parameters."""
    spikes = int(health["sensors"]["baro"]["rejected"].get("pressure_spike", 0))
    if spikes or int(health["still_entries"]) or not (cfg.still.enabled or cfg.baro.spike_pa > 0.0):
        return cfg
    return cfg.with_updates({"still.enabled": False, "baro.spike_pa": 0.0})


# NIS counted for a measurement of the first evaluation that another one does not innovate (the
# filter reset and was re-initialising there): a large, finite penalty
MISSING_NIS = 100.0


def _aligned(ref: Array, t: Array) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """(rows of ``ref``, rows of ``t``) of the stamps the two have in common."""
    idx = np.clip(np.searchsorted(ref, t), 0, max(ref.size - 1, 0))
    ok = (ref.size > 0) & (ref[idx] == t) if ref.size else np.zeros(t.size, dtype=bool)
    return idx[ok], np.flatnonzero(ok)


@dataclass
class Evaluation:
    values: dict[str, float]  # physical parameter values
    result: OfflineResult
    nis: dict[str, Array]  # per sensor, at the estimate rows (NaN: no such measurement)


@dataclass
class Criterion:
    """J(values) over one or more series (bags) of the same canopy."""

    system: System
    cfg: EstimatorConfig
    series: Sequence[SampleSeries]
    names: tuple[str, ...]
    skip_s: float = 1.0  # innovations of the first seconds after the first estimate are left out
    builder: SystemBuilder = system_with
    evaluations: int = 0
    #: time of each pseudo-residual of the last call, s after the series' first estimate (+1e6 s
    #: per further series, so that blocks never span two bags)
    times: Array = field(default_factory=lambda: np.zeros(0))
    _masks: list[dict[str, NDArray[np.bool_]]] | None = field(default=None, repr=False)
    _stamps: list[Array] = field(default_factory=list, repr=False)
    #: per series the configuration the filter runs with after the first evaluation (quiet_config)
    _run_cfgs: list[EstimatorConfig] | None = field(default=None, init=False, repr=False)
    #: evaluations may run in threads (pool.py): the counter and the first call's set-up
    _lock: threading.Lock = field(default_factory=threading.Lock, init=False, repr=False)

    def __post_init__(self) -> None:
        for n in self.names:
            if n not in PARAMETERS:
                raise ConfigError(f"parameter {n!r}: unknown; choose from " + ", ".join(PARAMETERS))

    def evaluate(self, values: Mapping[str, float]) -> list[Evaluation]:
        system = self.builder(self.system, values)
        cfgs = self._run_cfgs
        out = []
        for i, s in enumerate(self.series):
            res = run_offline(s, system, self.cfg if cfgs is None else cfgs[i])
            nis = {k: np.asarray(res.columns[f"nis_{k}"], dtype=float) for k in SENSORS}
            out.append(Evaluation(dict(values), res, nis))
        with self._lock:
            self.evaluations += 1
            if self._run_cfgs is None:
                self._run_cfgs = [quiet_config(self.cfg, ev.result.health) for ev in out]
        return out

    def with_series(self, series: Sequence[SampleSeries]) -> Criterion:
        """The same criterion (same measurement set) over other series of the same samples."""
        c = replace(self, series=list(series), evaluations=0)
        c._masks, c._stamps = self._masks, self._stamps  # its run configurations: from its own data
        return c

    def residuals(self, values: Mapping[str, float]) -> tuple[Array, Array, list[Evaluation]]:
        """:meth:`raw_residuals`, with a lag 0 < tau < MIN_TAU_S taken to first order in tau:
        the pseudo-residuals interpolated linearly between tau = 0 and MIN_TAU_S (the filter
        models no lag below MIN_TAU_S; this keeps the criterion smooth down to tau = 0)."""
        tau = values.get("tau", 0.0) if "tau" in self.names else 0.0
        if not 0.0 < tau < MIN_TAU_S:
            return self.raw_residuals(values)
        e0, w, _ = self.raw_residuals({**values, "tau": 0.0})
        e1, w, evs = self.raw_residuals({**values, "tau": MIN_TAU_S})
        f = tau / MIN_TAU_S
        return (1.0 - f) * e0 + f * e1, w, evs

    def raw_residuals(self, values: Mapping[str, float]) -> tuple[Array, Array, list[Evaluation]]:
        """(e, weights, evaluations): pseudo-residuals sqrt(NIS) over the fixed set of
        measurements of the first call, and the Fisher weight of each (2 for the accelerometer:
        the Gauss-Newton information of the norm of a 2-D whitened innovation is half of it in
        expectation)."""
        evs = self.evaluate(values)
        masks = self._masks
        if masks is None:
            with self._lock:
                if self._masks is None:
                    self._set_masks(evs)
                masks = self._masks
        assert masks is not None
        parts, weights, times = [], [], []
        for b, (ev, mask, ref) in enumerate(zip(evs, masks, self._stamps, strict=True)):
            for k in SENSORS:
                # the sensor's samples matched by stamp to the estimate rows that innovated it (an
                # IMU and a barometer sample may share a stamp: loggers that read both at once)
                rows = np.flatnonzero(mask[k])
                innovated = np.flatnonzero(np.isfinite(ev.nis[k]))
                a, c = _aligned(ref[rows], ev.result.t[innovated])
                full = np.full(ref.size, np.nan)
                full[rows[a]] = ev.nis[k][innovated[c]]
                v = full[mask[k]]
                parts.append(np.sqrt(np.where(np.isfinite(v), np.maximum(v, 0.0), MISSING_NIS)))
                weights.append(np.full(v.size, 2.0 if DIMENSION[k] == 2 else 1.0))
                times.append(ref[mask[k]] - ref[0] + 1e6 * b)
        self.times = np.concatenate(times)
        return np.concatenate(parts), np.concatenate(weights), evs

    def _set_masks(self, evs: list[Evaluation]) -> None:
        """Every measurement of the series from skip_s after the first estimate on, whatever the
        evaluation ``evs`` did (the first one: a caller that evaluates points concurrently
        evaluates one alone first, so that the set does not depend on the order of the threads)."""
        masks, stamps = [], []
        for ev, series in zip(evs, self.series, strict=True):
            t = series.t
            t0 = ev.result.t[0] if ev.result.t.size else (t[0] if t.size else 0.0)
            keep = t >= t0 + self.skip_s
            imu = (series.kind == IMU) & (self.cfg.mode != "baro_only")  # only what the filter fuses
            baro = (series.kind == BAROMETER) & (self.cfg.mode != "imu_only")
            masks.append({"accel": keep & imu, "gyro": keep & imu, "baro": keep & baro})
            stamps.append(t)
        self._stamps, self._masks = stamps, masks

    def counts(self) -> dict[str, int]:
        """Measurements per sensor in the criterion (after the first evaluation)."""
        if self._masks is None:
            return {}
        return {k: int(sum(int(np.count_nonzero(m[k])) for m in self._masks)) for k in SENSORS}
