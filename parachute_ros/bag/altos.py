"""Import an Altus Metrum AltOS CSV export (TeleMetrum, TeleMega, EasyMega...) into a bag.

AltOS CSV (``AltosCSV.java``): one header line ``#version,serial,...``, fields padded with
spaces, ``time`` in s from boost detect, ``pressure`` in Pa, ``acceleration`` in m/s^2 along the
airframe axis with the pad reading removed (0 at rest on the pad), ``speed`` the logger's own
vertical-speed estimate (m/s, up +), ``height`` (m AGL) and the first ``altitude`` (m MSL) from
the barometer, a second ``altitude`` column from GPS, GPS UTC date and time, and -- on devices
with an IMU -- ``accel_x/y/z`` (m/s^2) and ``gyro_roll/pitch/yaw`` (deg/s).

Conversion (documented for users in ``msg_docs/bags.md``):

* GPS rows repeat the sensor row with the same ``time``; only the first row of each ``time`` is
  kept for the sensor topics (the repeats carry identical sensor values).
* Stamps = epoch + time. The epoch is the GPS UTC time minus the AltOS time, the largest such
  difference over the rows with a GPS lock (the GPS time of a row is the last fix, never later
  than the row), so it is accurate to about a second; without GPS the epoch is 0.
* ``/baro`` (FluidPressure, Pa, variance 0 = unknown), ``/altos/acceleration`` (Vector3Stamped:
  x = logged axial acceleration, y = x + g0 = axial specific force assuming a vertical pad, z = 0),
  ``/reference/speed`` and ``/reference/height``, ``/altos/state`` (String, at each state
  change), ``/gps/fix`` (NavSatFix, at each new fix), and ``/imu/data`` only when the export has
  IMU columns with data (a TeleMetrum has no gyro, so its bag has no ``/imu/data``).
"""

from __future__ import annotations

import datetime as dt
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from parachute_ros.bag import topics
from parachute_ros.bag.cdr import encode_series, template_of
from parachute_ros.bag.csvtable import CsvTable, read_csv_table
from parachute_ros.bag.errors import BagError
from parachute_ros.bag.messages import (
    FLUID_PRESSURE,
    IMU,
    NAV_SAT_FIX,
    STRING,
    VECTOR3_STAMPED,
    fluid_pressure_message,
    imu_message,
    nav_sat_fix_message,
    serialize,
    string_message,
    vector3_stamped_message,
)
from parachute_ros.bag.writer import BagWriter, bag_size_bytes
from parachute_ros.core.model.atmosphere import G0

ALTOS_MISSING = 2147483647.0  # AltosLib.MISSING, written for absent values
ALTOS_FRAME = "altos_link"
REQUIRED = ("time", "pressure")
IMU_COLUMNS = (("accel_x", "accel_y", "accel_z"), ("gyro_roll", "gyro_pitch", "gyro_yaw"))


@dataclass
class AltosImport:
    path: Path
    rows: int  # data rows in the CSV
    unique_times: int  # rows kept after removing repeated time stamps
    epoch_ns: int
    counts: dict[str, int] = field(default_factory=dict)
    size_bytes: int = 0
    notes: list[str] = field(default_factory=list)


def gps_epoch_ns(table: CsvTable, time_s: NDArray[np.float64]) -> int | None:
    """UTC epoch of AltOS time 0 from the GPS columns (see the module docstring), or None."""
    needed = ("year", "month", "day", "hour", "minute", "second")
    if not all(table.has(n) for n in needed):
        return None
    cols = {n: table.numbers(n) for n in needed}
    locked = table.numbers("locked") if table.has("locked") else np.ones(time_s.size)
    best: float | None = None
    for k in np.flatnonzero((locked == 1) & (cols["year"] >= 2000)):
        try:
            y, mo, d, h, mi, s = (int(cols[n][k]) for n in needed)
            utc = dt.datetime(y, mo, d, h, mi, s, tzinfo=dt.UTC).timestamp()
        except ValueError:
            continue
        diff = utc - float(time_s[k])
        best = diff if best is None else max(best, diff)
    return None if best is None else round(best * 1e9)


def _first_of_each_time(time_s: NDArray[np.float64]) -> NDArray[np.intp]:
    order = np.argsort(time_s, kind="stable")
    t_sorted = time_s[order]
    keep = np.ones(order.size, dtype=bool)
    keep[1:] = t_sorted[1:] != t_sorted[:-1]
    return order[keep]


def import_altos(csv_path: str | Path, out: str | Path, *, storage: str = "mcap", force: bool = False,
                 epoch_s: float | None = None, compress: bool = True) -> AltosImport:
    table = read_csv_table(csv_path, comment="#")
    for name in REQUIRED:
        if not table.has(name):
            raise BagError(f"{table.path}: not an AltOS CSV export: no column {name!r}; columns are {table.names}")
    time_all = table.numbers("time")
    if np.any(~np.isfinite(time_all)):
        bad = int(np.flatnonzero(~np.isfinite(time_all))[0])
        raise BagError(f"{table.path}:{table.lines[bad]}: column 'time' is empty")
    epoch_ns = round(epoch_s * 1e9) if epoch_s is not None else gps_epoch_ns(table, time_all)
    result = AltosImport(path=Path(out), rows=len(table.rows), unique_times=0, epoch_ns=epoch_ns or 0)
    if epoch_ns is None:
        result.notes.append("no GPS time in the export: stamps are AltOS time + 0")
    keep = _first_of_each_time(time_all)
    tab = table.select(keep)
    result.unique_times = keep.size
    t = time_all[keep]
    ns = result.epoch_ns + np.round(t * 1e9).astype(np.int64)
    if np.any(ns < 0):
        raise BagError(f"{table.path}: stamps before 1970 (epoch {result.epoch_ns} ns, first time {t[0]:g} s); "
                       "pass an epoch")
    with BagWriter(out, storage=storage, force=force, compress=compress) as w:
        w.set_custom_data("parachute_ros.generator", "parachute-ros import-altos")
        w.set_custom_data("parachute_ros.source", str(table.path.name))
        w.set_custom_data("parachute_ros.epoch_ns", str(result.epoch_ns))
        _write_sensors(w, tab, ns, result)
        _write_events(w, tab, ns)
        result.counts = dict(w.counts)
    result.size_bytes = bag_size_bytes(out)
    return result


def _vectors(w: BagWriter, topic: str, ns: NDArray[np.int64], values: NDArray[np.float64], frame: str) -> None:
    good = np.all(np.isfinite(values), axis=1)
    w.add_topic(topic, VECTOR3_STAMPED)
    w.write_many(topic, ns[good].tolist(),
                 encode_series(template_of(vector3_stamped_message(0, frame)), ns[good], values[good]))


def _write_sensors(w: BagWriter, tab: CsvTable, ns: NDArray[np.int64], result: AltosImport) -> None:
    p = tab.numbers("pressure", missing=ALTOS_MISSING)
    good = np.isfinite(p) & (p > 0)
    if np.any(good) and float(np.median(p[good])) < 2000.0:  # an export in hPa (mbar), not Pa
        p = p * 100.0
        result.notes.append("pressure column read as hPa (median below 2000) and converted to Pa")
    w.add_topic(topics.BARO_TOPIC, FLUID_PRESSURE)
    tail = np.column_stack([p[good], np.zeros(int(good.sum()))])
    w.write_many(topics.BARO_TOPIC, ns[good].tolist(),
                 encode_series(template_of(fluid_pressure_message(0, topics.BARO_FRAME)), ns[good], tail))
    if tab.has("acceleration"):
        a = tab.numbers("acceleration", missing=ALTOS_MISSING)
        _vectors(w, topics.ALTOS_ACCEL, ns, np.column_stack([a, a + G0, np.zeros_like(a)]), ALTOS_FRAME)
    if tab.has("speed"):
        s = tab.numbers("speed", missing=ALTOS_MISSING)
        _vectors(w, topics.REFERENCE_SPEED, ns, np.column_stack([s, np.zeros_like(s), np.zeros_like(s)]), ALTOS_FRAME)
    if tab.has("height") and tab.has("altitude"):
        h, alt = tab.numbers("height", missing=ALTOS_MISSING), tab.numbers("altitude", missing=ALTOS_MISSING)
        _vectors(w, topics.REFERENCE_HEIGHT, ns, np.column_stack([h, alt, np.zeros_like(h)]), ALTOS_FRAME)
    _write_imu(w, tab, ns, result)


def _write_imu(w: BagWriter, tab: CsvTable, ns: NDArray[np.int64], result: AltosImport) -> None:
    acc_names, gyro_names = IMU_COLUMNS
    if not all(tab.has(n) for n in (*acc_names, *gyro_names)):
        result.notes.append("no IMU columns (accel_x/y/z, gyro_roll/pitch/yaw): no /imu/data")
        return
    acc = np.column_stack([tab.numbers(n, missing=ALTOS_MISSING) for n in acc_names])
    gyro = np.radians(np.column_stack([tab.numbers(n, missing=ALTOS_MISSING) for n in gyro_names]))
    good = np.all(np.isfinite(acc), axis=1) & np.all(np.isfinite(gyro), axis=1)
    if not np.any(good) or (np.all(acc[good] == 0.0) and np.all(gyro[good] == 0.0)):
        result.notes.append("IMU columns hold no data (all zero or missing): no /imu/data")
        return
    tail = np.zeros((int(good.sum()), 37))
    tail[:, 3], tail[:, 4] = 1.0, -1.0  # no orientation
    tail[:, 13:16], tail[:, 25:28] = gyro[good], acc[good]  # covariances 0 = unknown
    w.add_topic(topics.IMU_TOPIC, IMU)
    w.write_many(topics.IMU_TOPIC, ns[good].tolist(),
                 encode_series(template_of(imu_message(0, topics.IMU_FRAME)), ns[good], tail))


def _write_events(w: BagWriter, tab: CsvTable, ns: NDArray[np.int64]) -> None:
    if tab.has("state_name"):
        names = tab.text("state_name")
        w.add_topic(topics.ALTOS_STATE, STRING)
        previous = None
        for k, name in enumerate(names):
            if name != previous:
                w.write(topics.ALTOS_STATE, int(ns[k]), serialize(string_message(name)))
                previous = name
    if not all(tab.has(n) for n in ("latitude", "longitude", "altitude_2", "locked")):
        return
    lat, lon = tab.numbers("latitude", missing=ALTOS_MISSING), tab.numbers("longitude", missing=ALTOS_MISSING)
    alt, locked = tab.numbers("altitude_2", missing=ALTOS_MISSING), tab.numbers("locked")
    sec = tab.numbers("second") if tab.has("second") else np.zeros_like(lat)
    w.add_topic(topics.GPS_FIX, NAV_SAT_FIX)
    last: tuple[float, ...] | None = None
    for k in range(lat.size):
        fix = (float(lat[k]), float(lon[k]), float(alt[k]), float(sec[k]))
        if locked[k] != 1 or not all(math.isfinite(v) for v in fix[:3]) or fix == last:
            continue
        last = fix
        msg = nav_sat_fix_message(int(ns[k]), topics.GPS_FRAME, latitude=fix[0], longitude=fix[1], altitude=fix[2])
        w.write(topics.GPS_FIX, int(ns[k]), serialize(msg))
