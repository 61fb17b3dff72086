"""Import any logger's CSV into a bag, driven by a YAML column mapping.

The mapping (example with every key: ``config/import_maps/example.yaml``) names the time
column and its unit, and for each sensor the columns, units and axes::

    time: {column: t_ms, unit: ms, epoch_s: 0, duplicates: first}
    imu:
      accel: {unit: g, x: ax, y: "-ay", z: {column: az, sign: -1}, variance: 0.0}
      gyro: {unit: deg/s, x: gx, y: gy, z: gz}
    baro: {column: p_hpa, unit: hPa, variance_pa2: 0.0}
    reference: {speed: {column: vz, unit: m/s}}
    state: {column: state_letter, topic: /logger/state}

``state`` names a text column of the logger's own flight state (AltOS ``state_name``, FIRM
``state_letter``): a ``std_msgs/String`` is written at every change of its value. The bag's
custom data ``parachute_ros.epoch_ns`` holds ``time.epoch_s``: the stamps minus it are the
log's own clock (what ``estimate`` takes and writes as time).

An axis is a column name, ``-name`` (sign flipped) or ``{column, sign}``; the sensor's x/y/z are
those of the IMU frame (REP-103 FLU of the sensor; accelerations as specific force, +g up at
rest). Units are converted to SI with the factors in :data:`UNITS`. Rows with an empty field in
a sensor's columns are skipped for that sensor. Errors name the mapping field or the CSV column.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from parachute_ros.bag import topics
from parachute_ros.bag.cdr import encode_series, template_of
from parachute_ros.bag.csvtable import CsvTable, read_csv_table
from parachute_ros.bag.errors import BagError
from parachute_ros.bag.messages import (
    FLUID_PRESSURE,
    IMU,
    STRING,
    VECTOR3_STAMPED,
    fluid_pressure_message,
    imu_message,
    serialize,
    string_message,
    vector3_stamped_message,
)
from parachute_ros.bag.writer import BagWriter, bag_size_bytes
from parachute_ros.core.errors import ConfigError
from parachute_ros.core.validate import Section, read_yaml

Array = NDArray[np.float64]
_G0 = 9.80665
UNITS: dict[str, dict[str, float]] = {  # unit -> factor to SI
    "time": {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9},
    "pressure": {"Pa": 1.0, "hPa": 100.0, "mbar": 100.0, "kPa": 1000.0, "bar": 1e5, "psi": 6894.757293168,
                 "inHg": 3386.389},
    "accel": {"m/s^2": 1.0, "m/s2": 1.0, "g": _G0, "mg": _G0 * 1e-3, "ft/s^2": 0.3048},
    "gyro": {"rad/s": 1.0, "mrad/s": 1e-3, "deg/s": math.pi / 180.0, "dps": math.pi / 180.0},
    "speed": {"m/s": 1.0, "ft/s": 0.3048, "km/h": 1.0 / 3.6},
}


@dataclass
class CsvImport:
    path: Path
    rows: int
    counts: dict[str, int] = field(default_factory=dict)
    size_bytes: int = 0
    notes: list[str] = field(default_factory=list)


def _unit(sec: Section, kind: str, default: str | None = None) -> float:
    name = sec.string("unit", default) if default is not None else sec.string("unit")
    table = UNITS[kind]
    if name not in table:
        raise ConfigError(f"{sec.key('unit')}: unknown {kind} unit {name!r}; known: {sorted(table)}")
    return table[name]


def _axis(sec: Section, name: str) -> tuple[str, float]:
    raw = sec.raw(name)
    if isinstance(raw, str):
        return (raw[1:], -1.0) if raw.startswith("-") else (raw, 1.0)
    sub = Section(raw, sec.key(name))
    column = sub.string("column")
    sign = sub.number("sign", 1.0)
    if sign not in (1.0, -1.0):
        raise ConfigError(f"{sub.key('sign')}: must be 1 or -1, got {sign!r}")
    sub.finish()
    return column, sign


def _column(table: CsvTable, column: str, where: str) -> Array:
    if not table.has(column):
        raise BagError(f"{table.path}: mapping field {where} names column {column!r}, which is not in the CSV; "
                       f"columns are {table.names}")
    return table.numbers(column)


def _triad(table: CsvTable, sec: Section, kind: str) -> tuple[Array, float]:
    factor = _unit(sec, kind)
    cols = []
    for axis in ("x", "y", "z"):
        column, sign = _axis(sec, axis)
        cols.append(sign * factor * _column(table, column, sec.key(axis)))
    variance = sec.number("variance", 0.0, minimum=0.0)
    sec.finish()
    return np.column_stack(cols), variance


def _time(table: CsvTable, sec: Section, notes: list[str]) -> tuple[NDArray[np.int64], NDArray[np.intp], float]:
    column = sec.string("column")
    raw = _column(table, column, sec.key("column"))
    t = raw * _unit(sec, "time")
    epoch = sec.number("epoch_s", 0.0, minimum=0.0)
    duplicates = sec.string("duplicates", "first", choices=("first", "error"))
    sec.finish()
    if np.any(~np.isfinite(t)):
        k = int(np.flatnonzero(~np.isfinite(t))[0])
        raise BagError(f"{table.path}:{table.lines[k]}: time column {column!r} is empty")
    back = np.flatnonzero(np.diff(t) < 0)
    if back.size:
        k = int(back[0]) + 1
        raise BagError(f"{table.path}:{table.lines[k]}: time column {column!r} goes backwards "
                       f"({raw[k - 1]:g} -> {raw[k]:g})")
    keep = np.ones(t.size, dtype=bool)
    keep[1:] = t[1:] != t[:-1]
    if not np.all(keep):
        if duplicates == "error":
            k = int(np.flatnonzero(~keep)[0])
            raise BagError(f"{table.path}:{table.lines[k]}: time {raw[k]:g} repeats (time.duplicates: error)")
        notes.append(f"{int((~keep).sum())} rows with a repeated time stamp dropped (first row kept)")
    ns = np.round((t + epoch) * 1e9).astype(np.int64)
    return ns, np.flatnonzero(keep), epoch


def import_csv(csv_path: str | Path, mapping: str | Path | dict[str, Any], out: str | Path, *,
               storage: str = "mcap", force: bool = False, compress: bool = True) -> CsvImport:
    data = mapping if isinstance(mapping, dict) else read_yaml(Path(mapping))
    where = "mapping" if isinstance(mapping, dict) else str(mapping)
    top = Section(data, "")
    csv_sec = top.section("csv")
    table = read_csv_table(csv_path, delimiter=csv_sec.raw("delimiter", None), comment=csv_sec.raw("comment", None),
                           skip_rows=csv_sec.integer("skip_rows", 0, minimum=0))
    csv_sec.finish()
    result = CsvImport(path=Path(out), rows=len(table.rows))
    try:
        ns, keep, epoch = _time(table, top.section("time", required=True), result.notes)
        series = _sensor_series(table, top, keep)
        states = _states(table, top, keep)
        top.string("description", "")
        top.finish()
    except ConfigError as err:
        raise ConfigError(f"{where}: {err}") from err
    if not series:
        raise ConfigError(f"{where}: the mapping has no imu, baro or reference section; nothing to import")
    with BagWriter(out, storage=storage, force=force, compress=compress) as w:
        w.set_custom_data("parachute_ros.generator", "parachute-ros import-csv")
        w.set_custom_data("parachute_ros.source", Path(csv_path).name)
        w.set_custom_data("parachute_ros.epoch_ns", str(round(epoch * 1e9)))
        for topic, (msgtype, template, tail) in series.items():
            good = np.all(np.isfinite(tail), axis=1)
            w.add_topic(topic, msgtype)
            w.write_many(topic, ns[keep][good].tolist(), encode_series(template, ns[keep][good], tail[good]))
            if not np.all(good):
                result.notes.append(f"{topic}: {int((~good).sum())} rows with empty fields skipped")
        if states is not None:
            topic, names = states
            w.add_topic(topic, STRING)
            previous = None
            for k, name in zip(keep.tolist(), names, strict=True):
                if name != previous:
                    w.write(topic, int(ns[k]), serialize(string_message(name)))
                    previous = name
        result.counts = dict(w.counts)
    result.size_bytes = bag_size_bytes(out)
    return result


def _states(table: CsvTable, top: Section, keep: NDArray[np.intp]) -> tuple[str, list[str]] | None:
    """(topic, state text of every kept row) of the mapping's ``state`` section, or None."""
    if not top.has("state"):
        return None
    sec = top.section("state")
    column, topic = sec.string("column"), sec.string("topic", topics.LOGGER_STATE)
    sec.finish()
    if not table.has(column):
        raise BagError(f"{table.path}: mapping field {sec.key('column')} names column {column!r}, which is not in "
                       f"the CSV; columns are {table.names}")
    text = table.text(column)
    return topic, [text[k].strip() for k in keep.tolist()]


def _sensor_series(table: CsvTable, top: Section, keep: NDArray[np.intp]) -> dict[str, tuple[str, bytes, Array]]:
    series: dict[str, tuple[str, bytes, Array]] = {}
    if top.has("imu"):
        sec = top.section("imu")
        topic, frame = sec.string("topic", topics.IMU_TOPIC), sec.string("frame_id", topics.IMU_FRAME)
        acc, acc_var = _triad(table, sec.section("accel", required=True), "accel")
        gyro, gyro_var = _triad(table, sec.section("gyro", required=True), "gyro")
        sec.finish()
        tail = np.zeros((keep.size, 37))
        tail[:, 3], tail[:, 4] = 1.0, -1.0
        tail[:, 13:16], tail[:, [16, 20, 24]] = gyro[keep], gyro_var
        tail[:, 25:28], tail[:, [28, 32, 36]] = acc[keep], acc_var
        series[topic] = (IMU, template_of(imu_message(0, frame)), tail)
    if top.has("baro"):
        sec = top.section("baro")
        topic, frame = sec.string("topic", topics.BARO_TOPIC), sec.string("frame_id", topics.BARO_FRAME)
        column = sec.string("column")
        p = _column(table, column, sec.key("column")) * _unit(sec, "pressure")
        var = sec.number("variance_pa2", 0.0, minimum=0.0)
        sec.finish()
        tail = np.column_stack([p[keep], np.full(keep.size, var)])
        series[topic] = (FLUID_PRESSURE, template_of(fluid_pressure_message(0, frame)), tail)
    if top.has("reference"):
        sec = top.section("reference")
        spd = sec.section("speed", required=True)
        column, sign = spd.string("column"), spd.number("sign", 1.0)
        v = sign * _column(table, column, spd.key("column")) * _unit(spd, "speed", "m/s")
        spd.finish()
        sec.finish()
        zeros = np.zeros(keep.size)
        series[topics.REFERENCE_SPEED] = (VECTOR3_STAMPED, template_of(vector3_stamped_message(0, "logger")),
                                     np.column_stack([v[keep], zeros, zeros]))
    for name in ("imu", "baro", "reference", "state"):
        top.raw(name, None)
    return series
