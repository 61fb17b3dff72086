"""The samples of a still stretch, bounded, and the sensor calibration a descent filter takes
from them at the release (behaviour and figures: docs/real_logs.md "The still state").

:class:`StillRecord` keeps the raw samples :class:`~.still_monitor.StillMonitor` judged still,
the last ``KEEP_S`` of them: IMU rows (stamp s, specific force m/s^2, rate rad/s; sensor axes)
and barometer rows (stamp s, Pa). Memory: 56 bytes per IMU sample, 16 per barometer sample, at
most ``MAX_IMU_ROWS`` IMU rows (60 s at 2 kHz: 6.7 MB; 0.34 MB at 100 Hz).

:func:`calibrate_still` runs :func:`.calibration.calibrate` (Allan deviation over the still
segment, detrended pressure std) on them when the stretch lasted at least ``MIN_STILL_S`` and
returns the per-sample noise as estimator parameters (:func:`.calibration.estimator_updates`),
or why it cannot (too short, non-finite samples, a non-finite result). The samples are one still
segment already (the monitor's criteria over its 2 s window): the calibration searches none of
its own, whose 1 s pressure-rate test fails on a barometer noisier than about 3 Pa.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.sensors.calibration import calibrate, estimator_updates

Array = NDArray[np.float64]
KEEP_S = 60.0  # s of still samples kept (the newest)
MAX_IMU_ROWS = 120_000  # 60 s at 2 kHz
MAX_BARO_ROWS = 60_000  # 60 s at 1 kHz
# Shortest still stretch the noise is taken from, s: at the 12 Hz a logger drops to after apogee
# 5 s hold 60 barometer samples, whose std has a relative error 1/sqrt(2 n) = 9 %; 500 samples of a
# 100 Hz IMU give the Allan deviation at 1-4 samples within about 5 % (the 20 % of issue 18 at
# over 2 sigma).
MIN_STILL_S = 5.0
NOISE_KEYS = {"accel": "accel.noise_std", "gyro": "gyro.noise_std", "baro": "baro.noise_std"}


class _Rows:
    """A time-ordered buffer of float rows (column 0: the stamp), the newest ``keep_s`` of them."""

    def __init__(self, width: int, max_rows: int) -> None:
        self._data = np.empty((256, width))
        self._head = self._end = 0
        self._max = max_rows

    def __len__(self) -> int:
        return self._end - self._head

    def clear(self) -> None:
        self._head = self._end = 0

    def rows(self) -> Array:
        return self._data[self._head:self._end]

    def add(self, row: Array, keep_s: float) -> None:
        if self._end == self._data.shape[0]:
            live = self.rows().copy()
            if live.shape[0] >= self._max:
                live = live[live.shape[0] - self._max + 1:]
            if 2 * live.shape[0] > self._data.shape[0]:
                self._data = np.empty((min(2 * self._data.shape[0], self._max), self._data.shape[1]))
            self._data[:live.shape[0]] = live
            self._head, self._end = 0, live.shape[0]
        self._data[self._end] = row
        self._end += 1
        t0 = float(row[0]) - keep_s
        stamps = self._data[self._head:self._end, 0]
        if stamps[0] < t0:
            self._head += int(np.searchsorted(stamps, t0, side="left"))


class StillRecord:
    """The still samples of the current stretch (module docstring)."""

    def __init__(self, keep_s: float = KEEP_S) -> None:
        self.keep_s = keep_s
        self._imu = _Rows(7, MAX_IMU_ROWS)
        self._baro = _Rows(2, MAX_BARO_ROWS)

    def clear(self) -> None:
        self._imu.clear()
        self._baro.clear()

    def add_imu(self, t: float, accel: Array, gyro: Array) -> None:
        self._imu.add(np.array([t, *accel, *gyro], dtype=float), self.keep_s)

    def add_baro(self, t: float, p: float) -> None:
        self._baro.add(np.array([t, p], dtype=float), self.keep_s)

    def imu(self) -> Array:
        """(N, 7): stamp s, specific force m/s^2 (3), rate rad/s (3)."""
        return self._imu.rows()

    def baro(self) -> Array:
        """(N, 2): stamp s, pressure Pa."""
        return self._baro.rows()

    def seconds(self) -> float:
        """Span of the samples kept, s (0 without any)."""
        spans = [float(r[-1, 0] - r[0, 0]) for r in (self.imu(), self.baro()) if r.shape[0]]
        return max(spans, default=0.0)


@dataclass(frozen=True)
class StillCalibration:
    """The calibration of one still stretch: ``values`` (estimator parameter -> per-sample
    noise std) when ``ok``, else empty with the reason in ``text``."""

    ok: bool
    text: str  # what was found over which segment, or why nothing
    seconds: float  # span of the still samples kept, s
    values: dict[str, float] = field(default_factory=dict)
    segment_s: float = 0.0  # span of the calibration's still segment within them, s


def calibrate_still(record: StillRecord, *, use_imu: bool, use_baro: bool,
                    min_s: float = MIN_STILL_S) -> StillCalibration:
    """The per-sample noise of the fused sensors from the still samples (module docstring)."""
    seconds = record.seconds()
    if seconds < min_s:
        return StillCalibration(False, f"still stretch {seconds:.1f} s < {min_s:g} s", seconds)
    imu = record.imu() if use_imu else np.zeros((0, 7))
    baro = record.baro() if use_baro else np.zeros((0, 2))
    if not (np.all(np.isfinite(imu)) and np.all(np.isfinite(baro))):
        return StillCalibration(False, "non-finite samples in the still stretch", seconds)
    cal = calibrate(imu[:, 0], imu[:, 1:4], imu[:, 4:7], baro[:, 0], baro[:, 1], all_still=True)
    if cal.still_s is None:
        return StillCalibration(False, "; ".join(cal.notes[:1]) or "nothing to calibrate", seconds)
    segment = cal.still_s[1] - cal.still_s[0]
    if segment < min_s:  # e.g. 5 s of barometer samples but fewer of the IMU
        return StillCalibration(False, f"still IMU samples over {segment:.1f} s < {min_s:g} s", seconds, {},
                                segment)
    fused = [s for s, on in (("accel", use_imu), ("gyro", use_imu), ("baro", use_baro)) if on]
    found = estimator_updates(cal)
    values = {NOISE_KEYS[s]: float(found[NOISE_KEYS[s]]) for s in fused if NOISE_KEYS[s] in found}
    missing = [s for s in fused if NOISE_KEYS[s] not in values]
    bad = [k for k, v in values.items() if not (math.isfinite(v) and v > 0.0)]
    if missing or bad:
        return StillCalibration(False, "no finite positive noise for " + ", ".join(missing + bad), seconds,
                                {}, segment)
    how = "; ".join(cal.how[k] for k in ("imu_noise", "baro_noise") if k in cal.how)
    return StillCalibration(True, how, seconds, values, segment)
