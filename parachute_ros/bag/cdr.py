"""Vectorised CDR for messages whose payload ends in a block of float64 ("tail doubles").

In XCDR1 little endian (encapsulation ``00 01 00 00``), a message that starts with a
``std_msgs/Header`` has its stamp at bytes 4..12 (int32 sec, uint32 nanosec) and its frame_id
string at 12.. (uint32 length incl. NUL, chars). For the types below every field after the
strings is a float64, aligned to 8 with no trailing padding, so the last ``8 k`` bytes of the
message are exactly those k doubles, in field order, whatever the frame-id lengths are:

========================================  ===  ============================================
type                                       k    tail layout (index: field)
========================================  ===  ============================================
sensor_msgs/msg/Imu                        37   0-3 orientation xyzw, 4-12 orientation cov,
                                                13-15 angular velocity, 16-24 its cov,
                                                25-27 linear acceleration, 28-36 its cov
sensor_msgs/msg/FluidPressure              2    0 fluid_pressure, 1 variance
geometry_msgs/msg/Vector3Stamped           3    0-2 vector x y z
nav_msgs/msg/Odometry                      85   0-2 position, 3-6 orientation xyzw, 7-42 pose cov,
                                                43-45 twist linear, 46-48 twist angular, 49-84 cov
========================================  ===  ============================================

Encoding tiles one serialized template and overwrites stamps and tails with numpy; decoding
stacks equal-length messages into a 2-D byte array and views the stamps and tails. Both are
checked against the typestore (de)serializer in the tests. Big-endian or XCDR2 payloads are
not handled here (:func:`decode_series` raises ValueError and the reader falls back to the
typestore).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

TAIL_DOUBLES: dict[str, int] = {
    "sensor_msgs/msg/Imu": 37,
    "sensor_msgs/msg/FluidPressure": 2,
    "geometry_msgs/msg/Vector3Stamped": 3,
    "nav_msgs/msg/Odometry": 85,
}
_LE_HEADER = b"\x00\x01"


def encode_series(template: bytes, stamps_ns: NDArray[np.int64], tail: NDArray[np.float64]) -> list[bytes]:
    """One serialized message per row: ``template`` with its stamp and tail doubles replaced."""
    if template[:2] != _LE_HEADER:
        raise ValueError("encode_series: template must be little-endian XCDR1 (encapsulation 00 01)")
    tail = np.ascontiguousarray(tail, dtype="<f8")
    n, k = tail.shape
    length = len(template)
    if stamps_ns.shape != (n,) or 12 + 8 * k > length:
        raise ValueError(f"encode_series: {stamps_ns.shape} stamps and a ({n}, {k}) tail do not fit the template")
    rows = np.tile(np.frombuffer(template, dtype=np.uint8), (n, 1))
    ns = np.asarray(stamps_ns, dtype=np.int64)
    rows[:, 4:8] = (ns // 1_000_000_000).astype("<i4").view(np.uint8).reshape(n, 4)
    rows[:, 8:12] = (ns % 1_000_000_000).astype("<u4").view(np.uint8).reshape(n, 4)
    rows[:, length - 8 * k:] = tail.view(np.uint8).reshape(n, 8 * k)
    flat = rows.tobytes()
    return [flat[i * length:(i + 1) * length] for i in range(n)]


def frame_id_of(data: bytes | memoryview) -> str:
    """The header frame_id of a little-endian message that starts with a std_msgs/Header."""
    raw = bytes(data[12:16])
    n = int.from_bytes(raw, "little")
    return bytes(data[16:16 + max(n - 1, 0)]).decode("utf-8", errors="replace")


def decode_series(datas: Sequence[bytes | memoryview], n_tail: int) -> tuple[
        NDArray[np.int64], NDArray[np.float64], list[str]]:
    """Header stamps (ns), tail doubles (N, n_tail) and frame ids of little-endian messages."""
    n = len(datas)
    if n == 0:
        return np.zeros(0, dtype=np.int64), np.zeros((0, n_tail)), []
    lengths = np.fromiter((len(d) for d in datas), dtype=np.int64, count=n)
    stamps = np.empty(n, dtype=np.int64)
    tail = np.empty((n, n_tail), dtype=np.float64)
    frames: list[str] = [""] * n
    for length in np.unique(lengths):
        idx = np.flatnonzero(lengths == length)
        if length < 12 + 8 * n_tail:
            raise ValueError(f"decode_series: a {length}-byte message is too short for {n_tail} tail doubles")
        joined = b"".join(datas) if idx.size == n else b"".join(bytes(datas[int(i)]) for i in idx)
        rows = np.frombuffer(joined, dtype=np.uint8).reshape(idx.size, int(length))
        if np.any(rows[:, 0] != 0) or np.any(rows[:, 1] != 1):
            raise ValueError("decode_series: not little-endian XCDR1 (encapsulation 00 01)")
        sec = rows[:, 4:8].copy().view("<i4").ravel().astype(np.int64)
        nsec = rows[:, 8:12].copy().view("<u4").ravel().astype(np.int64)
        stamps[idx] = sec * 1_000_000_000 + nsec
        tail[idx] = rows[:, int(length) - 8 * n_tail:].copy().view("<f8").reshape(idx.size, n_tail)
        middle = rows[:, 12:int(length) - 8 * n_tail]
        if bool(np.all(middle == middle[0])):
            name = frame_id_of(datas[int(idx[0])])
            for pos in idx:
                frames[pos] = name
            continue
        _, first, inverse = np.unique(middle, axis=0, return_index=True, return_inverse=True)
        names = [frame_id_of(datas[int(idx[j])]) for j in first]
        for pos, which in zip(idx, np.asarray(inverse).ravel(), strict=True):
            frames[pos] = names[which]
    return stamps, tail, frames


def template_of(msg: Any) -> bytes:
    """Serialized template of a typestore message (for :func:`encode_series`)."""
    from parachute_ros.bag.messages import serialize

    return serialize(msg)
