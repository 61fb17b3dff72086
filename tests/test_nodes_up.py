"""``parachute-ros up`` (Ctrl-C) and ``parachute-ros demo`` (the full live pipeline, short)."""

from __future__ import annotations

import json
import math
import signal
import time
from pathlib import Path

import psutil
import pytest
import yaml
from ros_helpers import REPO, cli, cli_popen

from parachute_ros.bag.reader import read_samples
from parachute_ros.core.estimation import EstimatorConfig

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def test_up_without_a_bag_stops_every_child_on_ctrl_c(tmp_path: Path) -> None:
    cfg = tmp_path / "estimator.yaml"
    cfg.write_text(yaml.safe_dump(EstimatorConfig.defaults().as_ros_parameters()))
    proc = cli_popen("up", "--quiet", "--estimator-params", str(cfg), str(REPO / "config/estimator_node.yaml"))
    assert proc.stderr is not None
    try:
        deadline = time.monotonic() + 40.0
        line = ""
        while "running; Ctrl-C stops everything" not in line and time.monotonic() < deadline:
            line = proc.stderr.readline()
            assert line or proc.poll() is None, f"up exited during start-up: {proc.stderr.read()}"
        children = psutil.Process(proc.pid).children(recursive=True)
        names = " ".join(" ".join(c.cmdline()) for c in children)
        assert "parachute_ros.ros.descent_estimator" in names and "parachute_ros.ros.stability_margins" in names
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert "stopped: descent_estimator (exit 0), stability_margins (exit 0)" in err
    _, alive = psutil.wait_procs(children, timeout=5)
    assert alive == []


def test_demo_runs_the_live_pipeline_and_scores_it(tmp_path: Path) -> None:
    out = tmp_path / "demo"
    res = cli("demo", "--out", str(out), "--duration", "5", "--bag-duration", "10", "--rate", "1", timeout=240)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "RMS error against the truth" in res.stdout and "stability at current altitude" in res.stdout
    summary = json.loads((out / "summary.json").read_text())
    # 10 s of 100 Hz IMU + 25 Hz baro; the demo scores the recorded /estimate, which the shipped
    # parameters publish at 50 Hz in measurement time (node.estimate_rate_hz): every second IMU sample,
    # 501 over 10 s; the shipped parameters also shed IMU samples when a loaded machine makes the
    # filter lag by more than 1 s (the exact count is test_nodes_pipeline's business)
    samples = len(read_samples(out / "drop"))
    assert samples == 1001 + 251 and 0.8 * 501 <= summary["estimates"] <= 501, summary["diagnostics"]
    rms = summary["rms_errors"]
    assert rms["descent_rate"] < 1.0 and math.degrees(rms["theta"]) < 6.0 and rms["altitude"] < 30.0
    current = summary["stability_current"]
    assert 900.0 < current["altitude_m"] < 1000.0  # released at 1000 m, ~7 m/s for 10 s
    assert summary["stability_ground"]["altitude_m"] == 0.0
    assert all(code == 0 for code in summary["exit_codes"].values())
    assert (out / "live.png").stat().st_size > 10_000 and (out / "run.png").is_file()
    assert (out / "live" / "metadata.yaml").is_file()
    _check_typed_recording(out / "live", n_estimates=summary["estimates"])


def _same(a: object, b: object) -> bool:
    """Field-by-field equality of two messages of different typestores (arrays by value)."""
    import numpy as np

    if hasattr(a, "__dataclass_fields__"):
        names = [n for n in a.__dataclass_fields__ if not n.isupper() and not n.startswith("__")]
        return all(_same(getattr(a, n), getattr(b, n)) for n in names)
    if isinstance(a, np.ndarray):
        return bool(np.array_equal(a, b))
    if isinstance(a, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return a == b


def _check_typed_recording(bag: Path, *, n_estimates: int) -> None:
    """The recording of ``up --record`` carries DescentEstimate and StabilityMargins with their
    definitions: rosbags reads every field from the bag's own schema (its default typestore does
    not know the types), and the package's typestore decodes the same values."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    from parachute_ros.bag import messages

    plain = get_typestore(Stores.ROS2_JAZZY)
    assert messages.DESCENT_ESTIMATE not in plain.types
    with AnyReader([bag], default_typestore=plain) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        assert types["/estimate"] == messages.DESCENT_ESTIMATE
        assert types["/stability/margins"] == types["/stability/ground/margins"] == messages.STABILITY_MARGINS
        assert types["/tf"] == "tf2_msgs/msg/TFMessage" and types["/estimate/markers"].endswith("MarkerArray")
        got: dict[str, list[object]] = {}
        for conn, _, raw in reader.messages([c for c in reader.connections if c.topic in (
                "/estimate", "/stability/margins", "/stability/ground/margins")]):
            msg = reader.deserialize(raw, conn.msgtype)
            assert _same(messages.deserialize(raw, conn.msgtype), msg)  # the package's typestore agrees
            got.setdefault(conn.topic, []).append(msg)
    est = got["/estimate"]
    assert len(est) == n_estimates
    ours = messages.typestore().types[messages.DESCENT_ESTIMATE]
    for m in est:
        for name in ours.__dataclass_fields__:  # every field present and finite
            if name.isupper() or name.startswith("__"):
                continue
            value = getattr(m, name)
            if isinstance(value, float):
                assert math.isfinite(value), name
        n = len(m.state_names)
        assert m.covariance.size == n * n and m.state.size == n and m.header.frame_id == "odom"
        assert m.child_frame_id == "base_link" and m.system_name == "default" and m.mode == "imu_baro"
    for topic in ("/stability/margins", "/stability/ground/margins"):
        margins = got[topic]
        assert margins and all(len(m.roots_real) == len(m.roots_imag) == 3 for m in margins), topic
        assert all(m.ground_level == (topic == "/stability/ground/margins") for m in margins)
    assert got["/stability/ground/margins"][-1].altitude == 0.0
