"""Reading a recording of the live pipeline (``parachute-ros up --record``) and scoring it.

No rclpy: the bag is read with :mod:`parachute_ros.bag.reader` (rosbags). Estimates come from the
``/estimate`` topic (``parachute_ros_interfaces/msg/DescentEstimate``; msg_docs/topics.md), the stability
results from ``/stability/report`` (the JSON of ``parachute-ros stability --json``), the truth from
the source bag's ``/truth/*`` topics (``read_truth``). Errors are evaluated at the estimate stamps,
the truth interpolated linearly there (truth is written on the simulation grid, the IMU stamps
carry the sensor's stamping jitter).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from parachute_ros.bag.messages import DESCENT_ESTIMATE, deserialize
from parachute_ros.bag.reader import read_raw

Array = NDArray[np.float64]
SCORED = ("altitude", "theta", "alpha", "speed", "descent_rate")  # estimate field = truth column
ANGLES = ("theta", "alpha")
ESTIMATE_TOPIC = "/estimate"
# Estimate field (the offline CSV's names) -> DescentEstimate field (value; its sigma: <field>_sigma)
FIELDS = {"altitude": "altitude", "theta": "pitch", "q": "pitch_rate", "alpha": "angle_of_attack",
          "u": "u", "w": "w", "speed": "speed", "descent_rate": "descent_rate",
          "lateral_velocity": "lateral_velocity"}


def read_estimates(bag: str | Path, topic: str = ESTIMATE_TOPIC) -> dict[str, Array]:
    """``t`` (s, header stamps) and, per entry of FIELDS, ``<field>`` and ``<field>_std`` of the
    DescentEstimate messages on ``topic``; {} when the bag has none."""
    raw = read_raw(bag, {topic: DESCENT_ESTIMATE})
    if topic not in raw or not len(raw[topic][1]):
        return {}
    msgs = [deserialize(d, DESCENT_ESTIMATE) for d in raw[topic][1]]
    out: dict[str, Array] = {"t": np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in msgs])}
    for field, name in FIELDS.items():
        out[field] = np.array([getattr(m, name) for m in msgs], dtype=np.float64)
        out[f"{field}_std"] = np.array([getattr(m, f"{name}_sigma") for m in msgs], dtype=np.float64)
    return out


def last_input_ns(bag: str | Path, topic: str = ESTIMATE_TOPIC) -> int | None:
    """Recording time (ns) of the last message on ``topic`` (the end of the replay's estimates)."""
    raw = read_raw(bag, {topic: DESCENT_ESTIMATE})
    if topic not in raw or not len(raw[topic][0]):
        return None
    return int(raw[topic][0][-1])


def read_reports(bag: str | Path, topic: str = "/stability/report") -> list[tuple[float, dict[str, Any]]]:
    """(receive time s, JSON object) of every stability report in the recording."""
    raw = read_raw(bag, {topic: "std_msgs/msg/String"})
    if topic not in raw:
        return []
    ns, datas = raw[topic]
    return [(int(n) * 1e-9, json.loads(deserialize(d, "std_msgs/msg/String").data))
            for n, d in zip(ns.tolist(), datas, strict=True)]


def last_statuses(bag: str | Path, *, until_ns: int | None = None) -> dict[str, tuple[int, str]]:
    """Status name -> (level, message) of the last diagnostics each status appeared in; with
    ``until_ns`` (recording time, ns) the last recorded before it. A recording of a replay is
    stamped with the bag's ``/clock``, which stops with the replay: everything after it (the
    inputs' silence) is recorded at the last clock time."""
    raw = read_raw(bag, {"/diagnostics": "diagnostic_msgs/msg/DiagnosticArray"})
    out: dict[str, tuple[int, str]] = {}
    ns, datas = raw.get("/diagnostics", (np.zeros(0, dtype=np.int64), []))
    for n, data in zip(ns.tolist(), datas, strict=True):
        if until_ns is not None and n >= until_ns:
            continue
        for st in deserialize(data, "diagnostic_msgs/msg/DiagnosticArray").status:
            level = st.level[0] if isinstance(st.level, bytes | bytearray) else int(st.level)
            out[st.name] = (level, st.message)
    return out


def rms_errors(est: dict[str, Array], truth: dict[str, Array], *, settle_s: float) -> dict[str, float]:
    """RMS of estimate - truth per SCORED field, over estimates ``settle_s`` after the first one."""
    t = est["t"]
    keep = t >= t[0] + settle_s
    out = {}
    for field in SCORED:
        if field not in est or field not in truth or not np.any(keep):
            continue
        ref = np.interp(t[keep], truth["t"], truth[field])
        out[field] = float(np.sqrt(np.mean((est[field][keep] - ref) ** 2)))
    return out


def summary_lines(errors: dict[str, float], n_estimates: int, report: dict[str, Any] | None,
                  ground: dict[str, Any] | None, statuses: dict[str, tuple[int, str]]) -> list[str]:
    units = {"altitude": "m", "speed": "m/s", "descent_rate": "m/s"}
    lines = [f"estimate (DescentEstimate) messages received: {n_estimates} (at most node.estimate_rate_hz; every "
             "estimate is on estimate/odometry: see the coverage)", "RMS error against the truth (after settling):"]
    for field, value in errors.items():
        shown = f"{math.degrees(value):.3f} deg" if field in ANGLES else f"{value:.3f} {units[field]}"
        lines.append(f"  {field:14s} {shown}")
    for name, rep in (("current altitude", report), ("ground level", ground)):
        if rep is None:
            continue
        ev = ", ".join(f"{re:+.4f}{im:+.4f}j" for re, im in rep["eigenvalues"])
        zeta, period, crit = rep["damping_ratio"], rep["period_s"], rep["critical_CN_alpha"]
        lines.append(f"stability at {name} ({rep['altitude_m']:.1f} m, V0 {rep['equilibrium']['V0']:.3f} m/s):")
        lines.append(f"  pitch roots     {ev} 1/s")
        if zeta is not None:
            lines.append(f"  damping ratio   {zeta:.4f}, period {period:.3f} s")
        lines.append(f"  Routh-Hurwitz   {'stable' if rep['routh_hurwitz']['stable'] else 'UNSTABLE'}; "
                     f"dCN/dalpha {rep['derived']['CN_alpha']:.4f} /rad, critical "
                     + (f"{crit:.4f} /rad (margin {rep['derived']['CN_alpha'] - crit:+.4f})" if crit is not None
                        else "none"))
    names = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}
    lines.append("diagnostics at the end of the replay (the last before its last estimate):")
    lines += [f"  {names.get(level, level)}: {name}: {msg}" for name, (level, msg) in sorted(statuses.items())]
    return lines


def plot(est: dict[str, Array], truth: dict[str, Array] | None, reports: list[tuple[float, dict[str, Any]]],
         path: Path, *, spatial: bool = False) -> None:
    """The recorded estimates with their 2-sigma bands, the truth and the margins over time;
    ``spatial``: the node ran the 3-D filter, whose pitch and angle of attack are the tilt and alpha_t."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t0 = est["t"][0]
    t = est["t"] - t0
    theta, alpha = ("tilt θt (deg)", "total angle of attack αt (deg)") if spatial else \
        ("pitch θ (deg)", "angle of attack α (deg)")
    rows = [("altitude", "altitude (m MSL)", 1.0), ("theta", theta, math.degrees(1.0)),
            ("alpha", alpha, math.degrees(1.0)), ("descent_rate", "descent rate (m/s)", 1.0)]
    fig, axes = plt.subplots(len(rows) + 1, 1, figsize=(9, 12), sharex=True)
    for ax, (field, label, k) in zip(axes, rows, strict=False):
        if field not in est:
            continue
        v, s = est[field] * k, est[f"{field}_std"] * k
        ax.fill_between(t, v - 2 * s, v + 2 * s, alpha=0.25, label="±2σ")
        ax.plot(t, v, lw=1.0, label="live estimate")
        if truth is not None and field in truth:
            ax.plot(truth["t"] - t0, truth[field] * k, "k--", lw=0.8, label="truth")
        ax.set_ylabel(label)
    ax = axes[-1]
    # receive times of the recording are bag time (the recorder runs on /clock); a report received
    # before the recorder's first /clock carries time 0 and is left out of the time axis
    reports = [(w, r) for w, r in reports if w >= t0 - 1.0]
    if reports:
        rt = np.array([w for w, _ in reports]) - t0
        zeta = [r["damping_ratio"] if r["damping_ratio"] is not None else np.nan for _, r in reports]
        growth = [max(z[0] for z in r["eigenvalues"]) for _, r in reports]
        ax.plot(rt, zeta, "o-", label="damping ratio ζ")
        ax.plot(rt, growth, "s-", label="largest Re λ (1/s)")
        ax.set_ylabel("predicted stability")
        ax.axhline(0.0, color="k", lw=0.5)
    ax.set_xlabel("t since the first estimate (s)")
    for a in axes:
        a.grid(True, alpha=0.3)
        a.legend(loc="upper right", fontsize=8)
    fig.suptitle("parachute_ros live pipeline: descent_estimator and stability_margins over DDS")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
