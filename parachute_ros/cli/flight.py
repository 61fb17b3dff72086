"""The flight of a log as ``estimate`` and ``calibrate`` see it: its phases, and the sensors'
residual noise in the steady ones."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from parachute_ros.bag.reader import read_states
from parachute_ros.core.evaluation.phases import Flight, detect_phases
from parachute_ros.core.sensors import still
from parachute_ros.core.sensors.series import SampleSeries


def detect_flight(bag: Path, series: SampleSeries) -> Flight | None:
    """The log's phases, or None when it has no barometer or no event (a plain drop from its
    first sample: estimated as before, from the first sample to the last)."""
    b, i = series.baro, series.imu
    if b.t.size < 20:
        return None
    mask = still.still_baro_mask(b.t, b.pressure_pa)
    if i.t.size:
        mask &= still.on_stamps(i.t, still.still_imu_mask(i.t, i.accel, i.gyro), b.t)
    flight = detect_phases(b.t, b.pressure_pa, states=read_states(bag), imu_t=i.t if i.t.size else None,
                           accel=i.accel if i.t.size else None, still_mask=mask)
    plain = not flight.events and all(p.name == "descent" for p in flight.phases)
    return None if plain or not flight.steady() else flight


def in_flight_noise(series: SampleSeries, flight: Flight | None) -> dict[str, float]:
    """Per-sample residual std (second differences) over the steady phases: accel, gyro, baro."""
    if flight is None:
        return {}
    windows = [p.steady for p in flight.steady() if p.steady is not None]
    out: dict[str, float] = {}
    for name, t, columns in (("accel", series.imu.t, series.imu.accel), ("gyro", series.imu.t, series.imu.gyro),
                             ("baro", series.baro.t, series.baro.pressure_pa[:, None])):
        sel = np.zeros(t.size, dtype=bool)
        for a, b in windows:
            sel |= (t >= a) & (t <= b)
        if np.count_nonzero(sel) > 50:
            rate = 1.0 / float(np.median(np.diff(t[sel])))
            out[name] = float(np.median([still.highpass_density(columns[sel, j], rate) * math.sqrt(rate / 2.0)
                                         for j in range(columns.shape[1])]))
    return out
