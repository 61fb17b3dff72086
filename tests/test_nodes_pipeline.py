"""A synthetic drop bag replayed live over DDS through both nodes (real processes, /clock).

One replay (module fixture) of a 12 s drop of the default system (IMU 100 Hz, baro 25 Hz) at
rate 1, with ``use_sim_time``; the tests then check the outputs received in this process (the
typed ``DescentEstimate`` / ``StabilityMargins``, odometry, /tf, markers) against the offline
estimator on the same samples, the stability CLI, and the diagnostics.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from nodes_harness import (
    Listener,
    estimator,
    play,
    stability,
    stability_cli_json,
    stamp_ns,
    statuses,
    wait_until_drained,
)
from parachute_ros_interfaces.msg import DescentEstimate, StabilityMargins
from ros_helpers import cli
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import MarkerArray

from parachute_ros.bag import messages
from parachute_ros.bag.reader import _decode, read_raw, read_samples, read_vectors
from parachute_ros.bag.synthetic import DropBagOptions, make_drop_bag
from parachute_ros.core.estimation import EstimatorConfig, load_estimator_config
from parachute_ros.core.evaluation.offline import run_offline
from parachute_ros.core.model.system import load_system
from parachute_ros.core.sensors.models import load_sensor_profile
from parachute_ros.core.sensors.samples import ImuSample
from parachute_ros.ros.recording import FIELDS

pytestmark = [pytest.mark.ros, pytest.mark.slow]

# the offline tool's Vector3Stamped topics (x = value, y = sigma) -> the DescentEstimate field
OFFLINE_TOPICS = {"/estimate/altitude": "altitude", "/estimate/pitch": "pitch", "/estimate/pitch_rate": "pitch_rate",
                  "/estimate/angle_of_attack": "angle_of_attack", "/estimate/speed": "speed",
                  "/estimate/descent_rate": "descent_rate", "/estimate/lateral_velocity": "lateral_velocity"}


def offline(bag: Path, cfg_path: Path, *, received: dict[str, tuple[float, float]]) -> dict[float, dict[str, float]]:
    """The offline tool's run (``run_offline``, what ``parachute-ros estimate`` does) on the bag's
    samples between the first and last stamp the node received per sensor; t -> field values."""
    def kept(s: Any) -> bool:
        lo, hi = received["imu" if isinstance(s, ImuSample) else "baro"]
        return lo <= s.t <= hi

    res = run_offline([s for s in read_samples(bag) if kept(s)], load_system("default"),
                      load_estimator_config(cfg_path))
    cols = res.columns
    return {float(t): {k: float(v[i]) for k, v in cols.items()} for i, t in enumerate(cols["t"])}


@pytest.fixture(scope="module")
def replay(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    tmp = tmp_path_factory.mktemp("pipeline")
    bag = tmp / "drop"
    make_drop_bag(load_system("default"), load_sensor_profile("consumer"), bag,
                  DropBagOptions(duration_s=12.0, imu_rate_hz=100.0, baro_rate_hz=25.0, truth_rate_hz=50.0))
    cfg = tmp / "estimator.yaml"
    cfg.write_text(yaml.safe_dump(EstimatorConfig.defaults().as_ros_parameters()))
    lis = Listener()
    topics = {"/estimate/odometry": Odometry, "/stability/report": String, "/diagnostics": DiagnosticArray,
              "/estimate": DescentEstimate, "/stability/margins": StabilityMargins,
              "/stability/ground/margins": StabilityMargins, "/tf": TFMessage, "/estimate/markers": MarkerArray}
    for topic, typ in topics.items():
        lis.subscribe(topic, typ)
    # the node never sheds here (node.max_backlog_s 0) and its input queues hold the whole bag: on a
    # loaded machine it may fall behind, it must still process every sample
    est = estimator(tmp / "estimator.log", "-p", "node.max_backlog_s:=0.0", "-p", "node.input_queue_depth:=5000",
                    estimator_yaml=cfg)
    stab = stability(tmp / "stability.log")
    try:
        lis.wait_for_publishers(["/estimate/odometry", "/stability/report"])
        res = play(bag, "--rate", "1.0")
        wait_until_drained(lis)
        diag = lis.get("/diagnostics")
        data = {"bag": bag, "cfg": cfg, "play": res.stdout, "msgs": {t: lis.get(t) for t in topics}, "diag": diag}
    finally:
        codes = (est.stop(), stab.stop())
        lis.close()
    data["exit_codes"] = codes
    data["logs"] = (est.text(), stab.text())
    raw = read_raw(bag, {"/imu/data": messages.IMU, "/baro": messages.FLUID_PRESSURE})
    data["input_ns"] = {t: _decode(raw[t][1], m)[0].tolist()
                        for t, m in (("/imu/data", messages.IMU), ("/baro", messages.FLUID_PRESSURE))}
    return data


@pytest.fixture(scope="module")
def expected(replay: dict[str, Any]) -> dict[float, dict[str, float]]:
    return offline(replay["bag"], replay["cfg"], received=_received(replay))


def _filter_statuses(replay: dict[str, Any]) -> list[dict[str, Any]]:
    return statuses(replay["diag"], "descent_estimator: Filter")


def _received(replay: dict[str, Any]) -> dict[str, tuple[float, float]]:
    """First and last stamp each input topic delivered to the node (its topic status reports them)."""
    out = {}
    for kind, topic in (("imu", "imu/data"), ("baro", "baro")):
        st = [s for s in statuses(replay["diag"], f"descent_estimator: {topic} topic")
              if "First message stamp (s)" in s["values"]]
        out[kind] = (float(st[-1]["values"]["First message stamp (s)"]),
                     float(st[-1]["values"]["Last message stamp (s)"]))
    return out


def test_nodes_exit_cleanly_on_sigint(replay: dict[str, Any]) -> None:
    assert replay["exit_codes"] == (0, 0), replay["logs"]


def test_an_estimate_for_every_sample_stamped_with_its_measurement(replay: dict[str, Any],
                                                                   expected: dict[float, Any]) -> None:
    odo = replay["msgs"]["/estimate/odometry"]
    live_ns = [stamp_ns(m) for m in odo]
    inputs = set(replay["input_ns"]["/imu/data"]) | set(replay["input_ns"]["/baro"])
    assert set(live_ns) <= inputs  # every output carries an input's exact stamp
    assert live_ns == sorted(live_ns)  # in measurement order
    received = _received(replay)
    # best-effort delivery: at most 0.3 s at either end may miss the node while DDS matches the
    # player's writers or the player tears them down; every sample in between must be processed
    for kind, topic in (("imu", "/imu/data"), ("baro", "/baro")):
        ns = replay["input_ns"][topic]
        assert received[kind][0] - min(ns) * 1e-9 < 0.3 and max(ns) * 1e-9 - received[kind][1] < 0.3
    assert {n * 1e-9 for n in live_ns} == set(expected)
    assert len(odo) >= 0.95 * len(inputs)
    # estimate (DescentEstimate) and /tf: the stamps of odometry messages, 50 Hz
    # (node.estimate_rate_hz) in measurement time: the first estimate at least 0.9 * 20 ms after
    # the last (IMU every 10 ms: every second)
    scalar_ns = [stamp_ns(m) for m in replay["msgs"]["/estimate"]]
    assert set(scalar_ns) <= set(live_ns) and scalar_ns == sorted(scalar_ns)
    gaps = np.diff(scalar_ns) * 1e-9
    assert gaps.min() >= 0.018 and gaps.max() < 0.03 and abs(np.median(gaps) - 0.02) < 1e-3
    assert [stamp_ns(m.transforms[0]) for m in replay["msgs"]["/tf"]] == scalar_ns
    # the markers at 10 Hz (node.marker_rate_hz): with the first estimate (IMU or barometer) at
    # least 0.9 * 0.1 s after the last ones, so 0.09 to 0.1 s apart
    marker_ns = [stamp_ns(m.markers[0]) for m in replay["msgs"]["/estimate/markers"]]
    assert set(marker_ns) <= set(live_ns) and len(marker_ns) > 100
    mgaps = np.diff(marker_ns) * 1e-9
    assert mgaps.min() >= 0.09 - 1e-9 and mgaps.max() < 0.1 + 0.005, (mgaps.min(), mgaps.max())


def test_tf_equals_the_odometry_pose(replay: dict[str, Any]) -> None:
    """odom -> base_link on /tf received by a subscriber is the odometry pose of the same stamp."""
    odo = {stamp_ns(m): m for m in replay["msgs"]["/estimate/odometry"]}
    tfs = replay["msgs"]["/tf"]
    assert len(tfs) > 400
    for msg in tfs:
        (tf,) = msg.transforms
        o = odo[stamp_ns(tf)]
        assert (tf.header.frame_id, tf.child_frame_id) == ("odom", "base_link") == (o.header.frame_id,
                                                                                    o.child_frame_id)
        p, q = o.pose.pose.position, o.pose.pose.orientation
        tr, rot = tf.transform.translation, tf.transform.rotation
        assert (tr.x, tr.y, tr.z, rot.x, rot.y, rot.z, rot.w) == (p.x, p.y, p.z, q.x, q.y, q.z, q.w)


def test_live_estimates_equal_the_offline_estimator(replay: dict[str, Any], expected: dict[float, Any]) -> None:
    odo = {stamp_ns(m) * 1e-9: m for m in replay["msgs"]["/estimate/odometry"]}
    diffs = []
    for t, m in odo.items():
        e = expected[t]
        theta = -2.0 * math.atan2(m.pose.pose.orientation.y, m.pose.pose.orientation.w)
        diffs.append([m.pose.pose.position.z - e["altitude"], theta - e["theta"], m.twist.twist.linear.x - e["u"],
                      -m.twist.twist.linear.z - e["w"], -m.twist.twist.angular.y - e["q"],
                      m.pose.covariance[14] - e["altitude_std"] ** 2])
    # identical sample sequences give identical estimates (quaternion round trip: 1e-15 rad; the
    # offline run is one compiled loop, the node calls the compiled step per sample: last-bit
    # differences, 1e-12 relative)
    assert np.max(np.abs(diffs)) < 1e-9
    estimates = replay["msgs"]["/estimate"]
    assert len(estimates) > 400
    for m in estimates:
        e = expected[stamp_ns(m) * 1e-9]
        for field, name in FIELDS.items():
            assert np.allclose([getattr(m, name), getattr(m, f"{name}_sigma")], [e[field], e[f"{field}_std"]],
                               rtol=1e-12, atol=1e-12), name
        n = len(m.state_names)
        cov = np.array(m.covariance).reshape(n, n)
        assert list(m.state_names[:5]) == ["altitude", "theta", "u", "w", "q"]
        assert np.allclose(cov, cov.T, rtol=1e-9, atol=1e-12 * np.max(np.diag(cov)))  # the filter's P
        assert np.allclose(np.sqrt(np.diag(cov)[:5]), [e["altitude_std"], e["theta_std"], e["u_std"], e["w_std"],
                                                       e["q_std"]], rtol=1e-12, atol=1e-12)
        assert np.allclose(m.state[:5], [m.altitude, m.pitch, m.u, m.w, m.pitch_rate], rtol=0, atol=0)
        assert (m.header.frame_id, m.child_frame_id, m.system_name, m.mode) == ("odom", "base_link", "default",
                                                                                "imu_baro")
        assert m.resets == 0 and len(m.nis) == len(m.nis_sensors) and all(v >= 0.0 for v in m.nis)


def test_live_estimates_equal_the_estimate_cli(replay: dict[str, Any], tmp_path: Path) -> None:
    """``parachute-ros estimate`` on the same bag and parameters writes the same estimate topics."""
    received = _received(replay)
    first_ns = {t: min(ns) for t, ns in replay["input_ns"].items()}
    assert (received["imu"][0], received["baro"][0]) == (first_ns["/imu/data"] * 1e-9, first_ns["/baro"] * 1e-9)
    res = cli("estimate", str(replay["bag"]), "--system", "default", "--config", str(replay["cfg"]),
              "--out", str(tmp_path / "offline"), "--no-plots", timeout=300)
    assert res.returncode == 0, res.stderr
    last = min(hi for _, hi in received.values())  # the node may have missed the player's last messages
    for topic, name in OFFLINE_TOPICS.items():
        got = read_vectors(tmp_path / "offline" / "estimates", topic)
        assert got is not None, topic
        ns, values = got
        live = [m for m in replay["msgs"]["/estimate"] if stamp_ns(m) * 1e-9 <= last]
        offline_rows = [(n, v) for n, v in zip(ns.tolist(), values.tolist(), strict=True) if n * 1e-9 <= last + 1e-6]
        assert len(offline_rows) > 1000 and len(live) > 400, topic  # the live scalars: at most 50 Hz
        # the CLI writes every estimate and rounds float seconds back to ns (< 1 us); on a stamp
        # shared by an IMU and a barometer sample the node publishes the scalars of the first (IMU)
        by_us: dict[int, Any] = {}
        for n, v in offline_rows:
            by_us.setdefault(round(n * 1e-3), v)
        for m in live:
            v = by_us.get(round(stamp_ns(m) * 1e-3))
            if v is None:
                v = by_us.get(round(stamp_ns(m) * 1e-3) + 1, by_us.get(round(stamp_ns(m) * 1e-3) - 1))
            assert np.allclose([getattr(m, name), getattr(m, f"{name}_sigma"), 0.0], v, rtol=1e-12,
                               atol=1e-12), topic


def test_outputs_are_finite(replay: dict[str, Any]) -> None:
    for m in replay["msgs"]["/estimate/odometry"]:
        p, t = m.pose, m.twist
        values = [p.pose.position.z, p.pose.orientation.y, p.pose.orientation.w, t.twist.linear.x,
                  t.twist.linear.z, t.twist.angular.y, *p.covariance, *t.covariance]
        assert all(math.isfinite(v) for v in values)


def test_stability_report_equals_the_cli(replay: dict[str, Any]) -> None:
    reports = replay["msgs"]["/stability/report"]
    assert len(reports) >= 5  # about 1 Hz over 12 s of playback
    last = json.loads(reports[-1].data)
    assert last == stability_cli_json(last["altitude_m"])
    alt_stamps = {stamp_ns(m): m.altitude for m in replay["msgs"]["/estimate"]}
    margins = replay["msgs"]["/stability/margins"]
    assert len(margins) == len(reports)
    m = margins[-1]
    assert alt_stamps[stamp_ns(m)] == last["altitude_m"] == m.altitude  # analysed at that estimate
    ev = last["eigenvalues"]
    assert list(m.roots_real) == [z[0] for z in ev] and list(m.roots_imag) == [z[1] for z in ev]
    assert (m.damping_ratio, m.damping_rate, m.period) == (last["damping_ratio"], last["damping_rate"],
                                                           last["period_s"])
    cn, crit = last["derived"]["CN_alpha"], last["critical_CN_alpha"]
    assert (m.cn_alpha, m.critical_cn_alpha, m.cn_alpha_margin) == (cn, crit, cn - crit)
    assert (m.air_density, m.trim_speed) == (last["derived"]["rho"], last["equilibrium"]["V0"])
    assert m.routh_hurwitz_stable == last["routh_hurwitz"]["stable"]
    assert list(m.routh_hurwitz_margins) == list(last["routh_hurwitz"]["margins"].values())
    assert (m.system_name, m.ground_level, m.spin_rate) == ("default", False, 0.0)
    ground = replay["msgs"]["/stability/ground/margins"][-1]
    assert ground.ground_level and ground.altitude == 0.0 and stamp_ns(ground) == stamp_ns(m)


def test_diagnostics_ok_while_the_bag_plays(replay: dict[str, Any]) -> None:
    filt = _filter_statuses(replay)
    assert len(filt) >= 5
    during = []  # filter statuses published while both inputs were arriving, after initialisation
    for msg in replay["diag"]:
        by_name = {s["name"]: s for s in statuses([msg], "descent_estimator: ")}
        f = by_name.get("descent_estimator: Filter diagnostic updater")
        topics = [by_name.get(f"descent_estimator: {t} topic status") for t in ("imu/data", "baro")]
        if f and f["values"].get("initialized") == "true" and all(t and t["level"] == 0 for t in topics):
            during.append(f)
    assert len(during) >= 5, [s["message"] for s in filt]
    assert all(s["level"] == 0 for s in during), [s["message"] for s in during if s["level"]]
    assert all(s["message"].startswith("tracking: altitude") for s in during)
    final = filt[-1]["values"]
    assert int(final["published estimates"]) == len(replay["msgs"]["/estimate/odometry"])
    assert final["resets"] == "0"
    assert not [k for k in final if k.startswith(("node_rejected.", "sample_rejected."))]
    topic = statuses(replay["diag"], "descent_estimator: imu/data topic")
    active = [s for s in topic if s["values"]["Events in window"] not in ("0", "1") and s["level"] == 0]
    assert active and abs(float(active[-1]["values"]["Actual frequency (Hz)"]) - 100.0) < 1.0
