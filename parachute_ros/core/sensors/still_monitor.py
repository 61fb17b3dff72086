"""The still (not yet released) state of a store from its raw samples: on the pad, on the ground,
hanging from a crane (behaviour and figures: docs/real_logs.md).

A descent filter fed a store that does not move takes it for a steady descent that disagrees
with every sample. :class:`StillMonitor` watches the raw samples: over the last ``WINDOW_S`` every
specific force within ``ACCEL_TOL_MPS2`` of g, every rate component below ``GYRO_TOL_RPS`` and
the pressure's least-squares trend below ``PRESSURE_RATE_PA_S``. While it holds, the estimators
report the still state and keep no descent filter (``core/estimation/still.py``); the first sample
that breaks it starts the descent filter, with the mean rate of the still stretch as the gyro bias
(std sigma / sqrt(n)) and, with ``calibrate``, the sensor noise of the stretch's samples
(:mod:`.still_record`: :attr:`StillMonitor.released` on that sample). Off without a barometer
(``imu_only``: a steady descent looks still). Like the spike test it reads the raw streams only:
the offline run (:meth:`StillMonitor.scan`) and the live node take the same decisions.
"""

from __future__ import annotations

import contextlib
import math
from collections import deque
from collections.abc import Iterator

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.sensors.still import G0, StillCriteria
from parachute_ros.core.sensors.still_record import StillCalibration, StillRecord, calibrate_still

Array = NDArray[np.float64]

# The still criteria (not parameters: a still store is still by any reasonable threshold) are
# those the log's still segments are found with (still.py, calibration and flight phases), over a
# causal window long enough for the pressure trend to resolve 0.5 m/s against 3-13 Pa of noise;
# they hold a store on a pad, on the ground or hanging from a crane that sways gently.
_CRITERIA = StillCriteria()
WINDOW_S = 2.0  # s (the segments' centred window is 1 s)
ACCEL_TOL_MPS2 = _CRITERIA.accel_tol_mps2  # | |f| - g |, m/s^2
GYRO_TOL_RPS = _CRITERIA.gyro_tol_rps  # every rate component, rad/s
PRESSURE_RATE_PA_S = _CRITERIA.pressure_rate_pa_s  # |least-squares pressure trend|, Pa/s


class StillMonitor:
    def __init__(self, *, enabled: bool, use_imu: bool, use_baro: bool, calibrate: bool = False) -> None:
        """``enabled``: ``still.enabled``; ``use_imu``, ``use_baro``: the streams the filter fuses;
        ``calibrate``: ``still.calibrate`` (keep the still samples, calibrate at the release)."""
        self.enabled = enabled and use_baro
        self.use_imu = use_imu
        self.use_baro = use_baro
        self.calibrate = calibrate
        self.record = StillRecord()  # the still samples of the current stretch (with calibrate)
        #: the calibration of the stretch that the last sample ended (None on every other sample)
        self.released: StillCalibration | None = None
        self.release_snapshots: dict[int, StillCalibration] = {}  # scan: sample -> released
        self._replay_release: StillCalibration | None = None
        self._imu: deque[tuple[float, bool]] = deque()  # (stamp, sample looks still)
        self._imu_bad = 0
        self._baro: deque[tuple[float, float]] = deque()  # (stamp - origin, pressure)
        self._origin: float | None = None
        self._flat: bool | None = None  # pressure trend of the window below tolerance (None: not yet fitted)
        self.still = False
        self.tilt = 0.0  # rad, of the last still IMU sample (store x over store z)
        self._replay: bool | None = None
        self._replay_p = math.nan
        self._replay_bias: tuple[Array, float] | None = None
        self.bias_snapshots: dict[int, tuple[Array, float]] = {}  # scan: sample -> gyro_bias()
        self.entries = 0  # times the monitor went from moving to still
        self._gsum, self._gsq, self._gn = np.zeros(3), np.zeros(3), 0  # rates of the still stretch

    def _imu_ok(self, t: float) -> bool:
        if not self.use_imu:
            return True
        return (not self._imu_bad and bool(self._imu) and t - self._imu[0][0] >= 0.9 * WINDOW_S)

    def _baro_ok(self, t: float) -> bool:
        b = self._baro
        if len(b) < 5 or (t - (self._origin or 0.0)) - b[0][0] < 0.9 * WINDOW_S:
            return False
        if self._flat is None:  # the trend of this window, once per barometer sample
            ts = np.array([x for x, _ in b])
            ps = np.array([p for _, p in b])
            self._flat = abs(float(np.polyfit(ts - ts.mean(), ps, 1)[0])) < PRESSURE_RATE_PA_S
        return self._flat

    def _verdict(self, t: float) -> bool:
        still = self._imu_ok(t) and self._baro_ok(t)
        if still and not self.still:
            self.entries += 1
            self.record.clear()
        elif self.still and not still:
            self.released = (calibrate_still(self.record, use_imu=self.use_imu, use_baro=self.use_baro)
                             if self.calibrate else StillCalibration(False, "still.calibrate is off",
                                                                     self.record.seconds()))
        self.still = still
        return still

    def update_imu(self, t: float, accel: Array, gyro: Array) -> bool:
        """Verdict after an IMU sample (stamp s, specific force m/s^2 and rate rad/s, sensor axes)."""
        self.released = None
        if self._replay is not None:
            self.still, self.released = self._replay, self._replay_release
            return self.still
        if not self.enabled:
            return False
        ok = abs(float(np.linalg.norm(accel)) - G0) < ACCEL_TOL_MPS2 and float(np.max(np.abs(gyro))) < GYRO_TOL_RPS
        self._imu.append((t, ok))
        self._imu_bad += not ok
        while self._imu and t - self._imu[0][0] > WINDOW_S:
            self._imu_bad -= not self._imu.popleft()[1]
        was = self.still
        if self._verdict(t):
            if not was:  # a new still stretch: its own gyro bias
                self._gsum, self._gsq, self._gn = np.zeros(3), np.zeros(3), 0
            g = np.asarray(gyro, dtype=float)
            if self.calibrate:
                self.record.add_imu(t, np.asarray(accel, dtype=float), g)
            self._gsum += g
            self._gsq += g * g
            self._gn += 1
        return self.still

    def gyro_bias(self, min_samples: int = 100) -> tuple[Array, float] | None:
        """(mean rate (3,) rad/s in sensor axes, std of that mean) over the last still stretch:
        the gyro bias a descent filter started after it takes; None with fewer samples."""
        if self._replay is not None:
            return self._replay_bias
        if self._gn < min_samples:
            return None
        mean = self._gsum / self._gn
        var = np.maximum(self._gsq / self._gn - mean * mean, 0.0)
        return mean, float(np.sqrt(np.median(var) / self._gn))

    def update_baro(self, t: float, p: float) -> bool:
        """Verdict after a barometer sample (stamp s, pressure Pa)."""
        self.released = None
        if self._replay is not None:
            self.still, self.released = self._replay, self._replay_release
            return self.still
        if not self.enabled:
            return False
        if self._origin is None:
            self._origin = t
        self._baro.append((t - self._origin, p))
        self._flat = None
        while self._baro and (t - self._origin) - self._baro[0][0] > WINDOW_S:
            self._baro.popleft()
        still = self._verdict(t)
        if still and self.calibrate:
            self.record.add_baro(t, p)
        return still

    def pressure(self) -> float:
        """Mean pressure of the window, Pa (the one of the replayed sample while replaying)."""
        if self._replay is not None:
            return self._replay_p
        return float(np.mean([p for _, p in self._baro])) if self._baro else math.nan

    def scan(self, kinds: NDArray[np.int64], t: Array, imu_a: Array, imu_g: Array, p: Array,
             use: NDArray[np.bool_]) -> tuple[NDArray[np.bool_], Array]:
        """Verdicts and window pressures (Pa) of the samples in order (kind 0 IMU with rows of
        imu_a, imu_g; 1 barometer with p); samples with ``use`` False are not seen. The gyro bias
        and the release calibration each sample saw: :attr:`bias_snapshots`,
        :attr:`release_snapshots`."""
        out, pressure = np.zeros(t.size, dtype=bool), np.full(t.size, math.nan)
        self.bias_snapshots, self.release_snapshots = {}, {}
        if not self.enabled:
            return out, pressure
        for k in np.flatnonzero(use):
            out[k] = (self.update_imu(float(t[k]), imu_a[k], imu_g[k]) if kinds[k] == 0
                      else self.update_baro(float(t[k]), float(p[k])))
            if self.released is not None:
                self.release_snapshots[int(k)] = self.released
            if out[k]:
                pressure[k] = self.pressure()
            elif self._gn:
                bias = self.gyro_bias()
                if bias is not None:
                    self.bias_snapshots[int(k)] = bias
        return out, pressure

    @contextlib.contextmanager
    def replaying(self, verdict: bool, pressure: float, bias: tuple[Array, float] | None = None,
                  release: StillCalibration | None = None) -> Iterator[None]:
        """The verdict (window pressure, gyro bias, release calibration) :meth:`scan` gave a
        sample, without updating the windows again."""
        self._replay, self._replay_p, self._replay_bias = verdict, pressure, bias
        self._replay_release = release
        try:
            yield
        finally:
            self._replay, self._replay_release = None, None
