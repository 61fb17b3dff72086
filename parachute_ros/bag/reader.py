"""Reading drop-test bags into the physics core's sample types (the estimator's input).

API (all functions take the bag directory, or its ``.mcap`` / ``.db3`` file):

``read_samples(path, *, imu_topic="/imu/data", baro_topic="/baro", missing="error")``
    ``list[ImuSample | BaroSample]`` merged and sorted by header stamp (ties: IMU first).
    ``t`` is the header stamp in seconds since the epoch. An Imu message whose
    ``orientation_covariance[0] == -1`` gives ``orientation=None`` (and ``orientation_cov=None``);
    a FluidPressure variance of 0 gives ``variance_pa2=None`` (unknown). Pass ``imu_topic=None``
    (or ``baro_topic=None``) to skip a sensor; ``missing="skip"`` skips absent topics instead of
    raising (at least one of them must exist).
``read_imu_arrays(path, topic)`` / ``read_baro_arrays(path, topic)``
    the same data as numpy arrays (:class:`ImuArrays`, :class:`BaroArrays`), for vectorised use;
    ``read_imu_baro_truth(path, imu_topic, baro_topic)`` both and ``read_truth``'s in one pass
    over the bag (each of the others reads every chunk of it).
``read_truth(path) -> dict[str, ndarray] | None``
    ground truth of synthetic bags: ``t`` (s, header stamps), ``t_sim`` (s from the simulation
    start), ``x_e``, ``altitude`` (m, model origin O), ``u``, ``w`` (m/s, body axes), ``theta``,
    ``q``, ``q_dot``, ``alpha``, ``descent_rate``, ``lateral_velocity``, ``speed``, ``k11``,
    ``k33``, ``delta``; 3-D drops add ``north``, ``orientation_x/y/z/w`` (store frame in ENU), ``v``,
    ``p``, ``r``, ``alpha_t``, ``tilt``, ``spin_rate``, ``wind_east/north/up``, ``accel_x/y/z`` and
    ``angular_accel_x/y/z`` (store frame); ``None`` when the bag has no ``/truth/odometry``.
``read_reference(path) -> dict[str, ndarray] | None``
    a logger's own estimates (AltOS): ``t``, ``vertical_speed`` (m/s, up +), ``descent_rate``
    (m/s, down +), ``height_agl``, ``altitude_msl`` (m, NaN if absent); ``None`` without
    ``/reference/speed``.
``bag_topics(path)`` / ``bag_custom_data(path)``
    topic -> (type, count), and the metadata ``custom_data`` strings.

Errors are :class:`~.errors.BagError` naming the bag and the reason: missing path, not a bag,
corrupt or truncated storage, no messages, missing topic, wrong message type. Decoding is
vectorised (:mod:`.cdr`); 120 000 Imu messages read in well under two seconds.
"""

from __future__ import annotations

import math
import sqlite3
import struct
from collections.abc import Iterator, Sequence
from contextlib import contextmanager, suppress
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray
from rosbags.rosbag2 import Reader
from rosbags.rosbag2.errors import ReaderError

from parachute_ros.bag import topics
from parachute_ros.bag.cdr import TAIL_DOUBLES, decode_series
from parachute_ros.bag.errors import BagError
from parachute_ros.bag.fastmcap import raw_messages
from parachute_ros.bag.messages import FLUID_PRESSURE, IMU, ODOMETRY, STRING, VECTOR3_STAMPED, deserialize
from parachute_ros.core.sensors.samples import BaroSample, ImuSample
from parachute_ros.core.sensors.series import BaroColumns, ImuColumns, SampleSeries, empty_baro, empty_imu

Array = NDArray[np.float64]
_CORRUPT = (ReaderError, struct.error, EOFError, sqlite3.DatabaseError, ValueError, KeyError, IndexError,
            OSError, RuntimeError)


@contextmanager
def open_bag(path: str | Path) -> Iterator[Reader]:
    """An open rosbags Reader; every failure becomes a BagError naming the bag."""
    p = Path(path)
    if not p.exists():
        raise BagError(f"bag {str(p)!r}: no such file or directory")
    if p.is_file() and (p.parent / "metadata.yaml").is_file():
        p = p.parent
    if p.is_dir() and not (p / "metadata.yaml").is_file():
        raise BagError(f"bag {str(p)!r}: not a rosbag2 bag (no metadata.yaml in the directory)")
    try:
        reader = Reader(p)
        reader.open()
    except FileNotFoundError as err:
        raise BagError(f"bag {str(p)!r}: a storage file is missing ({err})") from err
    except _CORRUPT as err:
        raise BagError(f"bag {str(p)!r}: cannot open, corrupt or truncated ({type(err).__name__}: {err})") from err
    try:
        yield reader
    finally:
        with suppress(*_CORRUPT):
            reader.close()


def bag_topics(path: str | Path) -> dict[str, tuple[str, int]]:
    with open_bag(path) as reader:
        return {c.topic: (c.msgtype, c.msgcount) for c in reader.connections}


def bag_custom_data(path: str | Path) -> dict[str, str]:
    p = Path(path)
    p = p.parent if p.is_file() else p
    meta = p / "metadata.yaml"
    try:
        st = meta.stat()
    except OSError as err:
        raise BagError(f"bag {str(p)!r}: cannot read metadata.yaml ({err})") from err
    return dict(_custom_data(str(meta.resolve()), st.st_mtime_ns, st.st_size))


@lru_cache(maxsize=64)
def _custom_data(meta: str, _mtime_ns: int, _size: int) -> dict[str, str]:
    """The custom_data of one version of a metadata.yaml (cached by path, mtime and size: the
    readers of one bag ask several times)."""
    from ruamel.yaml import YAML  # YAML 1.2, as rosbags reads the file

    try:
        data = YAML(typ="safe").load(Path(meta).read_text())
    except (OSError, ValueError) as err:
        raise BagError(f"bag {str(Path(meta).parent)!r}: cannot read metadata.yaml ({err})") from err
    info = (data or {}).get("rosbag2_bagfile_information", {}) if isinstance(data, dict) else {}
    return {str(k): str(v) for k, v in ((info or {}).get("custom_data") or {}).items()}


def read_raw(path: str | Path, wanted: dict[str, str | None]) -> dict[str, tuple[NDArray[np.int64], list[bytes]]]:
    """Raw messages of the topics in ``wanted`` (topic -> expected type or None), by receive time.

    Topics absent from the bag are absent from the result; a topic with another type raises.
    """
    with open_bag(path) as reader:
        if reader.message_count == 0:
            raise BagError(f"bag {str(reader.path)!r}: contains no messages")
        conns = [c for c in reader.connections if c.topic in wanted]
        for c in conns:
            expected = wanted[c.topic]
            if expected is not None and c.msgtype != expected:
                raise BagError(f"bag {str(reader.path)!r}: topic {c.topic!r} has type {c.msgtype!r}, "
                               f"expected {expected!r}")
        if not conns:
            return {}
        try:
            fast = raw_messages(reader, {c.topic for c in conns})
            if fast is not None:
                out = fast
            else:
                out = {c.topic: ([], []) for c in conns}
                for conn, stamp_ns, data in reader.messages(connections=conns):
                    entry = out[conn.topic]
                    entry[0].append(stamp_ns)
                    entry[1].append(data)
        except _CORRUPT as err:
            raise BagError(f"bag {str(reader.path)!r}: corrupt or truncated while reading "
                           f"({type(err).__name__}: {err})") from err
    result = {}
    for topic, (stamps, datas) in out.items():
        ns = np.asarray(stamps, dtype=np.int64)
        if ns.size and np.any(np.diff(ns) < 0):
            order = np.argsort(ns, kind="stable")
            ns, datas = ns[order], [datas[i] for i in order.tolist()]
        result[topic] = (ns, datas)
    return result


def _sec(ns: NDArray[np.int64]) -> Array:
    return (ns * 1e-9).astype(np.float64)


def _missing(path: str | Path, topic: str) -> BagError:
    available = sorted(bag_topics(path))
    return BagError(f"bag {str(path)!r}: no topic {topic!r}; topics in the bag: {available}")


def _decode(datas: Sequence[bytes], msgtype: str) -> tuple[NDArray[np.int64], Array, list[str]]:
    k = TAIL_DOUBLES[msgtype]
    try:
        return decode_series(datas, k)
    except ValueError:
        return _decode_slow(datas, msgtype, k)


def _decode_slow(datas: Sequence[bytes], msgtype: str, k: int) -> tuple[NDArray[np.int64], Array, list[str]]:
    stamps, frames, tail = np.empty(len(datas), dtype=np.int64), [], np.empty((len(datas), k))
    for i, data in enumerate(datas):
        m = deserialize(data, msgtype)
        stamps[i] = m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
        frames.append(m.header.frame_id)
        tail[i] = _tail_of(m, msgtype)
    return stamps, tail, frames


def _tail_of(m: Any, msgtype: str) -> list[float]:
    def v3(v: Any) -> list[float]:
        return [v.x, v.y, v.z]

    def q4(q: Any) -> list[float]:
        return [q.x, q.y, q.z, q.w]

    if msgtype == IMU:
        return [*q4(m.orientation), *m.orientation_covariance, *v3(m.angular_velocity),
                *m.angular_velocity_covariance, *v3(m.linear_acceleration), *m.linear_acceleration_covariance]
    if msgtype == FLUID_PRESSURE:
        return [m.fluid_pressure, m.variance]
    if msgtype == VECTOR3_STAMPED:
        return v3(m.vector)
    p, t = m.pose, m.twist
    return [*v3(p.pose.position), *q4(p.pose.orientation), *p.covariance, *v3(t.twist.linear),
            *v3(t.twist.angular), *t.covariance]


@dataclass(frozen=True)
class ImuArrays:
    t: Array  # (N,) header stamps, s
    accel: Array  # (N, 3) m/s^2, specific force, sensor frame
    gyro: Array  # (N, 3) rad/s
    accel_cov: Array  # (N, 9)
    gyro_cov: Array  # (N, 9)
    orientation: Array  # (N, 4) x y z w
    orientation_cov: Array  # (N, 9); [:, 0] == -1 means "no orientation"
    frame_ids: list[str]


@dataclass(frozen=True)
class BaroArrays:
    t: Array  # (M,) s
    pressure_pa: Array
    variance_pa2: Array
    frame_ids: list[str]


def read_imu_arrays(path: str | Path, topic: str = topics.IMU_TOPIC) -> ImuArrays:
    return _imu_arrays(path, read_raw(path, {topic: IMU}), topic)


def _imu_arrays(path: str | Path, raw: dict[str, tuple[NDArray[np.int64], list[bytes]]], topic: str) -> ImuArrays:
    if topic not in raw:
        raise _missing(path, topic)
    stamps, tail, frames = _decode(raw[topic][1], IMU)
    return ImuArrays(t=_sec(stamps), orientation=tail[:, 0:4], orientation_cov=tail[:, 4:13],
                     gyro=tail[:, 13:16], gyro_cov=tail[:, 16:25], accel=tail[:, 25:28],
                     accel_cov=tail[:, 28:37], frame_ids=frames)


def read_baro_arrays(path: str | Path, topic: str = topics.BARO_TOPIC) -> BaroArrays:
    return _baro_arrays(path, read_raw(path, {topic: FLUID_PRESSURE}), topic)


def _baro_arrays(path: str | Path, raw: dict[str, tuple[NDArray[np.int64], list[bytes]]], topic: str) -> BaroArrays:
    if topic not in raw:
        raise _missing(path, topic)
    stamps, tail, frames = _decode(raw[topic][1], FLUID_PRESSURE)
    return BaroArrays(t=_sec(stamps), pressure_pa=tail[:, 0], variance_pa2=tail[:, 1], frame_ids=frames)


def _cov_tuples(cov: Array) -> list[tuple[float, ...]]:
    """Row tuples, sharing one tuple object for repeated rows (cheap for constant covariances)."""
    if cov.shape[0] and bool(np.all(cov == cov[0])):
        row = tuple(cov[0].tolist())
        return [row] * cov.shape[0]
    return [tuple(r) for r in cov.tolist()]


def _imu_samples(a: ImuArrays) -> list[ImuSample]:
    n = a.t.size
    acc_cov, gyr_cov = _cov_tuples(a.accel_cov), _cov_tuples(a.gyro_cov)
    has_ori = a.orientation_cov[:, 0] != -1.0
    oris: list[tuple[float, float, float, float] | None] = [None] * n
    ori_cov: list[tuple[float, ...] | None] = [None] * n
    if np.any(has_ori):
        rows, covs = a.orientation.tolist(), _cov_tuples(a.orientation_cov)
        for i in np.flatnonzero(has_ori).tolist():
            oris[i], ori_cov[i] = (rows[i][0], rows[i][1], rows[i][2], rows[i][3]), covs[i]
    accel = list(map(tuple, a.accel.tolist()))
    gyro = list(map(tuple, a.gyro.tolist()))
    return [ImuSample(t, acc, gyr, ac, gc, o, oc, f) for t, acc, gyr, ac, gc, o, oc, f in
            zip(a.t.tolist(), accel, gyro, acc_cov, gyr_cov, oris, ori_cov, a.frame_ids, strict=True)]


def _baro_samples(b: BaroArrays) -> list[BaroSample]:
    return [BaroSample(t=t, pressure_pa=p, variance_pa2=v if v > 0.0 else None, frame_id=f)
            for t, p, v, f in zip(b.t.tolist(), b.pressure_pa.tolist(), b.variance_pa2.tolist(), b.frame_ids,
                                  strict=True)]


def _sensor_topics(path: str | Path, imu_topic: str | None, baro_topic: str | None,
                   missing: Literal["error", "skip"], caller: str
                   ) -> dict[str, tuple[NDArray[np.int64], list[bytes]]]:
    """Raw messages of the IMU and barometer topics (absent ones refused unless ``missing`` is
    "skip" and one of them is present)."""
    wanted: dict[str, str | None] = {}
    if imu_topic:
        wanted[imu_topic] = IMU
    if baro_topic:
        wanted[baro_topic] = FLUID_PRESSURE
    if not wanted:
        raise BagError(f"{caller}: both imu_topic and baro_topic are None; nothing to read")
    raw = read_raw(path, wanted)
    absent = [t for t in wanted if t not in raw]
    if absent and (missing == "error" or len(absent) == len(wanted)):
        raise _missing(path, absent[0])
    return raw


def read_series(path: str | Path, *, imu_topic: str | None = topics.IMU_TOPIC,
                baro_topic: str | None = topics.BARO_TOPIC,
                missing: Literal["error", "skip"] = "error") -> SampleSeries:
    """IMU and barometer samples as columns (:class:`~parachute_ros.core.sensors.series.SampleSeries`),
    merged in header-stamp order, IMU first on equal stamps: what :func:`read_samples` returns,
    without one Python object per message."""
    raw = _sensor_topics(path, imu_topic, baro_topic, missing, "read_series")
    imu, baro = empty_imu(), empty_baro()
    ns_imu = ns_baro = np.zeros(0, dtype=np.int64)
    if imu_topic and imu_topic in raw:
        ns_imu, tail, _ = _decode(raw[imu_topic][1], IMU)
        imu = ImuColumns(t=_sec(ns_imu), orientation=tail[:, 0:4], orientation_cov=tail[:, 4:13],
                         gyro=tail[:, 13:16], gyro_cov=tail[:, 16:25], accel=tail[:, 25:28],
                         accel_cov=tail[:, 28:37])
    if baro_topic and baro_topic in raw:
        ns_baro, tail, _ = _decode(raw[baro_topic][1], FLUID_PRESSURE)
        var = np.where(np.isnan(tail[:, 1]), np.inf, tail[:, 1])  # a NaN variance is refused
        baro = BaroColumns(_sec(ns_baro), np.ascontiguousarray(tail[:, 0]), var)
    return SampleSeries.in_stamp_order(imu, baro, keys=(np.asarray(ns_imu, dtype=np.int64),
                                                        np.asarray(ns_baro, dtype=np.int64)))


def read_samples(path: str | Path, *, imu_topic: str | None = topics.IMU_TOPIC,
                 baro_topic: str | None = topics.BARO_TOPIC,
                 missing: Literal["error", "skip"] = "error") -> list[ImuSample | BaroSample]:
    """IMU and barometer samples merged in header-stamp order (see the module docstring)."""
    raw = _sensor_topics(path, imu_topic, baro_topic, missing, "read_samples")
    samples: list[ImuSample | BaroSample] = []
    keys: list[float] = []
    if imu_topic and imu_topic in raw:
        ns, tail, frames = _decode(raw[imu_topic][1], IMU)
        arr = ImuArrays(t=_sec(ns), orientation=tail[:, 0:4], orientation_cov=tail[:, 4:13], gyro=tail[:, 13:16],
                        gyro_cov=tail[:, 16:25], accel=tail[:, 25:28], accel_cov=tail[:, 28:37], frame_ids=frames)
        samples.extend(_imu_samples(arr))
        keys.extend(ns.tolist())
    if baro_topic and baro_topic in raw:
        ns, tail, frames = _decode(raw[baro_topic][1], FLUID_PRESSURE)
        samples.extend(_baro_samples(BaroArrays(_sec(ns), tail[:, 0], tail[:, 1], frames)))
        keys.extend(ns.tolist())
    order = np.argsort(np.asarray(keys, dtype=np.int64), kind="stable")
    return [samples[i] for i in order]


def read_vectors(path: str | Path, topic: str) -> tuple[NDArray[np.int64], Array] | None:
    """Header stamps (ns) and (N, 3) values of a Vector3Stamped topic, or None if absent."""
    raw = read_raw(path, {topic: VECTOR3_STAMPED})
    if topic not in raw:
        return None
    ns, tail, _ = _decode(raw[topic][1], VECTOR3_STAMPED)
    return ns, tail


def read_imu_baro_truth(path: str | Path, imu_topic: str = topics.IMU_TOPIC, baro_topic: str = topics.BARO_TOPIC
                        ) -> tuple[ImuArrays, BaroArrays, dict[str, Array] | None]:
    """:func:`read_imu_arrays`, :func:`read_baro_arrays` and :func:`read_truth` in one pass over the bag."""
    wanted = _truth_topics()
    for topic, msgtype in ((imu_topic, IMU), (baro_topic, FLUID_PRESSURE)):
        if wanted.get(topic, msgtype) != msgtype:
            raise BagError(f"bag {str(path)!r}: topic {topic!r} is a truth topic ({wanted[topic]}), not {msgtype}")
        wanted[topic] = msgtype
    raw = read_raw(path, wanted)
    return _imu_arrays(path, raw, imu_topic), _baro_arrays(path, raw, baro_topic), _truth(path, raw)


def _truth_topics() -> dict[str, str | None]:
    wanted: dict[str, str | None] = {topics.TRUTH_ODOMETRY: ODOMETRY}
    wanted.update({topic: VECTOR3_STAMPED for topic in (*topics.TRUTH_VECTORS, *topics.TRUTH_SENSOR_VECTORS,
                                                        *topics.TRUTH_VECTORS_3D, *topics.TRUTH_ACCEL_VECTORS_3D)})
    return wanted


def read_truth(path: str | Path) -> dict[str, Array] | None:
    """Ground truth of a synthetic bag (see the module docstring), or None if it has none."""
    return _truth(path, read_raw(path, _truth_topics()))


def _truth(path: str | Path, raw: dict[str, tuple[NDArray[np.int64], list[bytes]]]) -> dict[str, Array] | None:
    if topics.TRUTH_ODOMETRY not in raw:
        return None
    ns, odo, _ = _decode(raw[topics.TRUTH_ODOMETRY][1], ODOMETRY)
    out: dict[str, Array] = {
        "t": _sec(ns), "x_e": odo[:, 0], "altitude": odo[:, 2], "u": odo[:, 43], "w": -odo[:, 45],
        "theta": -2.0 * np.arctan2(odo[:, 4], odo[:, 6]),
    }
    if topics.TRUTH_CONING in raw:  # a 3-D drop: full orientation and twist
        out.update({"north": odo[:, 1], "orientation_x": odo[:, 3], "orientation_y": odo[:, 4],
                    "orientation_z": odo[:, 5], "orientation_w": odo[:, 6], "v": -odo[:, 44],
                    "p": odo[:, 46], "r": -odo[:, 48]})
    for topic, names in (*topics.TRUTH_VECTORS.items(), *topics.TRUTH_SENSOR_VECTORS.items(),
                         *topics.TRUTH_VECTORS_3D.items(), *topics.TRUTH_ACCEL_VECTORS_3D.items()):
        if topic not in raw:
            continue
        vns, vec, _ = _decode(raw[topic][1], VECTOR3_STAMPED)
        if not np.array_equal(vns, ns):
            vec = np.column_stack([np.interp(ns, vns, vec[:, j]) for j in range(3)])
        for j, name in enumerate(names):
            if name is not None:
                out[name] = vec[:, j]
    epoch = bag_custom_data(path).get("parachute_ros.epoch_ns")
    if epoch is not None and not epoch.strip().lstrip("-").isdigit():
        raise BagError(f"bag {str(path)!r}: metadata custom_data 'parachute_ros.epoch_ns' is {epoch!r}, "
                       "not an integer number of ns")
    out["t_sim"] = _sec(ns - int(epoch)) if epoch is not None else out["t"] - out["t"][0]
    return out


def log_epoch_s(path: str | Path) -> float:
    """Stamp (s since 1970) of time 0 of the log's own clock: ``parachute_ros.epoch_ns`` of the
    bag's custom data (importers and make-bag write it), 0 when absent (stamps are the log's
    clock). Log time = stamp - this."""
    epoch = bag_custom_data(path).get("parachute_ros.epoch_ns")
    if epoch is None:
        return 0.0
    if not epoch.strip().lstrip("-").isdigit():
        raise BagError(f"bag {str(path)!r}: metadata custom_data 'parachute_ros.epoch_ns' is {epoch!r}, "
                       "not an integer number of ns")
    return int(epoch) * 1e-9


def read_states(path: str | Path) -> list[tuple[float, str]]:
    """The logger's own flight-state changes, (stamp s, state) in order: ``/altos/state``
    (import-altos) or ``/logger/state`` (import-csv ``state``); [] when the bag has neither."""
    wanted: dict[str, str | None] = {topics.ALTOS_STATE: STRING, topics.LOGGER_STATE: STRING}
    raw = read_raw(path, wanted)
    out: list[tuple[float, str]] = []
    for topic in (topics.ALTOS_STATE, topics.LOGGER_STATE):
        if topic in raw:
            ns, datas = raw[topic]
            out += [(int(n) * 1e-9, str(deserialize(d, STRING).data)) for n, d in zip(ns.tolist(), datas, strict=True)]
    return sorted(out)


def read_reference(path: str | Path) -> dict[str, Array] | None:
    """A logger's own speed/height estimates (``/reference/*``), or None if absent."""
    speed = read_vectors(path, topics.REFERENCE_SPEED)
    if speed is None:
        return None
    ns, v = speed
    out = {"t": _sec(ns), "vertical_speed": v[:, 0], "descent_rate": -v[:, 0]}
    height = read_vectors(path, topics.REFERENCE_HEIGHT)
    nan = np.full(ns.shape, math.nan)
    if height is None:
        out["height_agl"], out["altitude_msl"] = nan, nan.copy()
    else:
        hns, h = height
        out["height_agl"] = np.interp(ns, hns, h[:, 0])
        out["altitude_msl"] = np.interp(ns, hns, h[:, 1])
    return out
