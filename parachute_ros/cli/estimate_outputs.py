"""Files written by ``parachute-ros estimate``: CSVs, plots, and the MCAP with estimate topics.

MCAP (``<out>/estimates/``, a rosbag2 directory): every topic of the input bag copied unchanged,
plus (geometry_msgs/Vector3Stamped with x = value, y = 1-sigma std, z = 0, frame ``world``; the
layout of the live ``descent_estimator`` node, msg_docs/estimator.md)

``/estimate/altitude`` (m MSL of O), ``/estimate/pitch`` (rad), ``/estimate/pitch_rate`` (rad/s),
``/estimate/angle_of_attack`` (rad), ``/estimate/speed``, ``/estimate/descent_rate`` (down +),
``/estimate/lateral_velocity`` (m/s), ``/estimate/odometry`` (nav_msgs/Odometry: pose of O in
ENU with orientation of the store frame, twist (u, 0, -w), (0, -q, 0) in the store frame FLU,
covariances of the estimated components, 1e6 on the others), ``/baseline/pitch`` and
``/baseline/descent_rate`` (the model-free baseline, same layout).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from parachute_ros.bag import topics
from parachute_ros.bag.cdr import encode_series, template_of
from parachute_ros.bag.messages import ODOMETRY, VECTOR3_STAMPED, odometry_message, vector3_stamped_message
from parachute_ros.bag.reader import bag_topics, read_raw
from parachute_ros.bag.writer import BagWriter
from parachute_ros.core.estimation import FIELDS
from parachute_ros.core.evaluation.offline import OfflineResult

Array = NDArray[np.float64]
SCALAR_TOPICS = {
    "/estimate/altitude": "altitude", "/estimate/pitch": "theta", "/estimate/pitch_rate": "q",
    "/estimate/angle_of_attack": "alpha", "/estimate/speed": "speed",
    "/estimate/descent_rate": "descent_rate", "/estimate/lateral_velocity": "lateral_velocity",
}
BASELINE_TOPICS = {"/baseline/pitch": "theta", "/baseline/descent_rate": "descent_rate"}
UNOBSERVED_VARIANCE = 1.0e6
POSE_MAP = {2: (0, 1.0), 4: (1, -1.0)}  # pose row: (state index over alt, th, u, w, q; sign)
TWIST_MAP = {0: (2, 1.0), 2: (3, -1.0), 4: (4, -1.0)}
UNITS = {"altitude": "m", "theta": "deg", "alpha": "deg", "u": "m/s", "w": "m/s", "q": "deg/s",
         "speed": "m/s", "descent_rate": "m/s", "lateral_velocity": "m/s"}
ANGLES = ("theta", "alpha", "q")


def write_columns(path: Path, columns: dict[str, Array], t0: float, header: list[str]) -> None:
    """CSV with ``t`` in s since ``t0`` (time 0 of the log's clock as a stamp, in the header)."""
    names = list(columns)
    data = np.column_stack([columns[n] for n in names])
    with path.open("w") as fh:
        for line in header:
            fh.write(f"# {line}\n")
        fh.write(f"# t = header stamp - t0 (the log's clock), t0 = {t0:.9f} s\n")
        fh.write(",".join(names) + "\n")
        data = np.where(np.isfinite(data), data, np.nan)  # inf is written as nan too
        fmt = ",".join(["%.10g"] * len(names)) + "\n"
        for start in range(0, data.shape[0], 10000):  # one formatting call per block of rows
            block = data[start:start + 10000]
            fh.write((fmt * block.shape[0]) % tuple(block.ravel().tolist()))


def _ns(t: Array) -> NDArray[np.int64]:
    return np.round(np.asarray(t) * 1e9).astype(np.int64)


def _cov36(cov5: Array, mapping: dict[int, tuple[int, float]]) -> Array:
    out = np.zeros((cov5.shape[0], 6, 6))
    for i in range(6):
        out[:, i, i] = UNOBSERVED_VARIANCE
    for r, (si, ssi) in mapping.items():
        for c, (sj, ssj) in mapping.items():
            out[:, r, c] = ssi * ssj * cov5[:, si, sj]
    return out.reshape(-1, 36)


def odometry_tail(res: OfflineResult) -> Array:
    c = res.columns
    n = res.t.size
    tail = np.zeros((n, 85))
    tail[:, 2] = c["altitude"]
    tail[:, 4], tail[:, 6] = np.sin(-0.5 * c["theta"]), np.cos(-0.5 * c["theta"])
    tail[:, 7:43] = _cov36(res.covariance, POSE_MAP)
    tail[:, 43], tail[:, 45] = c["u"], -c["w"]
    tail[:, 47] = -c["q"]
    tail[:, 49:85] = _cov36(res.covariance, TWIST_MAP)
    return tail


def write_mcap(bag: Path, out: Path, res: OfflineResult, *, force: bool) -> dict[str, int]:
    """Input topics copied and estimate topics added (see the module docstring)."""
    wanted: dict[str, str | None] = {t: ty for t, (ty, _) in bag_topics(bag).items()}
    raw = read_raw(bag, wanted)
    vec = template_of(vector3_stamped_message(0, topics.WORLD_FRAME))
    with BagWriter(out, storage="mcap", force=force) as w:
        for topic, (stamps, datas) in raw.items():
            w.add_topic(topic, str(wanted[topic]))
            w.write_many(topic, stamps.tolist(), datas)
        if res.t.size:
            ns = _ns(res.t)
            for topic, name in SCALAR_TOPICS.items():
                tail = np.column_stack([res.columns[name], res.columns[f"{name}_std"],
                                        np.zeros(res.t.size)])
                w.add_topic(topic, VECTOR3_STAMPED)
                w.write_many(topic, ns.tolist(), encode_series(vec, ns, tail))
            w.add_topic("/estimate/odometry", ODOMETRY)
            odo = template_of(odometry_message(0, topics.WORLD_FRAME, topics.ORIGIN_FRAME))
            w.write_many("/estimate/odometry", ns.tolist(),
                         encode_series(odo, ns, odometry_tail(res)))
        b = res.baseline
        ok = np.isfinite(b["theta"]) | np.isfinite(b["descent_rate"])
        if np.any(ok):
            bns = _ns(b["t"][ok])
            for topic, name in BASELINE_TOPICS.items():
                tail = np.column_stack([np.nan_to_num(b[name][ok]),
                                        np.nan_to_num(b[f"{name}_std"][ok]), np.zeros(bns.size)])
                w.add_topic(topic, VECTOR3_STAMPED)
                w.write_many(topic, bns.tolist(), encode_series(vec, bns, tail))
        counts = dict(w.counts)
    return counts


def plot_estimates(out_dir: Path, res: OfflineResult, t0: float, *,
                   truth: dict[str, Array] | None, reference: dict[str, Array] | None,
                   title: str) -> list[Path]:
    """One PNG per estimate: value with its +-2 sigma band, truth / baseline / logger if any."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    t = res.t - t0
    gaps = np.flatnonzero(np.diff(t) > 1.0) + 1  # between phases: no line across the gap
    t_line = np.insert(t, gaps, np.nan)
    for name in FIELDS:
        scale = math.degrees(1.0) if name in ANGLES else 1.0
        v, s = res.columns[name] * scale, res.columns[f"{name}_std"] * scale
        ylim = band_limits(v, s)
        v, s = np.insert(v, gaps, np.nan), np.insert(s, gaps, np.nan)
        fig, ax = plt.subplots(figsize=(10, 4))
        ax.fill_between(t_line, v - 2 * s, v + 2 * s, color="C0", alpha=0.25, lw=0, label="±2σ")
        ax.plot(t_line, v, color="C0", lw=1.0, label="UKF estimate")
        if truth is not None and name in truth:
            ax.plot(truth["t"] - t0, truth[name] * scale, color="k", lw=0.8, ls="--",
                    label="truth")
        b = res.baseline
        if name in ("theta", "descent_rate") and b["t"].size:
            ax.plot(b["t"] - t0, b[name] * scale, color="C3", lw=0.7, alpha=0.7,
                    label="model-free baseline")
        if name == "descent_rate" and reference is not None:
            ax.plot(reference["t"] - t0, reference["descent_rate"], color="C2", lw=0.7,
                    label="logger's own estimate")
        ax.set_xlim(float(t[0]), float(t[-1]))
        if ylim is not None:
            ax.set_ylim(*ylim)
        ax.set_xlabel("t [s]")
        ax.set_ylabel(f"{name} [{UNITS[name]}]")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
        ax.set_title(f"{title}: {name}")
        fig.tight_layout()
        path = out_dir / f"{name}.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        paths.append(path)
    return paths


def band_limits(value: Array, std: Array, *, quantile: float = 1.0, margin: float = 0.1
                ) -> tuple[float, float] | None:
    """y-range of a plot from the estimate and its +-2 sigma band only (the baseline's or a
    logger's start transients would otherwise squeeze the traces flat): the ``quantile`` % and
    100 - ``quantile`` % points of value -+ 2 std, widened by ``margin`` of the span; None
    without finite values."""
    lo, hi = value - 2.0 * std, value + 2.0 * std
    ok = np.isfinite(lo) & np.isfinite(hi)
    if not np.any(ok):
        return None
    a, b = float(np.percentile(lo[ok], quantile)), float(np.percentile(hi[ok], 100.0 - quantile))
    span = max(b - a, 1e-6 * max(1.0, abs(a), abs(b)))
    return a - margin * span, b + margin * span


def plot_consistency(out_dir: Path, series: dict[str, Any], t0: float, *, band: tuple[float, float],
                     title: str) -> Path:
    """``consistency.png``: the NEES over (theta, u, w, q) per sample after the convergence time,
    with its two-sided chi-square band (4 dof) and, for a bag with recorded sensor draws, the NEES
    given them (below the band = cautious, above = overconfident)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = series["t"] - t0
    fig, ax = plt.subplots(figsize=(10, 4))
    lo, hi = band
    ax.axhspan(lo, hi, color="C2", alpha=0.12, lw=0, label=f"95 % band [{lo:.2f}, {hi:.2f}]")
    inside = np.mean((series["nees"] >= lo) & (series["nees"] <= hi)) if t.size else math.nan
    ax.plot(t, series["nees"], color="C0", lw=0.6, label=f"NEES (in band {inside:.3f})")
    if "nees_given_draws" in series:
        g = series["nees_given_draws"]
        inside_g = np.mean((g >= lo) & (g <= hi)) if t.size else math.nan
        ax.plot(t, g, color="C1", lw=0.6, alpha=0.8,
                label=f"NEES given the run's sensor draws (in band {inside_g:.3f})")
    ax.set_yscale("log")
    if t.size:
        ax.set_xlim(float(t[0]), float(t[-1]))
    ax.set_xlabel("t [s]")
    ax.set_ylabel("NEES over θ, u, w, q [-]")
    ax.grid(True, alpha=0.3, which="both")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(f"{title}: consistency against truth")
    fig.tight_layout()
    path = out_dir / "consistency.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
