"""The Prometheus TeleMetrum flight (barometer only) replayed live through descent_estimator.

The main-parachute descent (bag time 163-220 s, about 740 pressure samples at ~13 Hz) is played
at rate 6 with /clock; the node runs in ``baro_only`` mode on the default system scaled to the
rocket (16.9 kg under a canopy sized for the measured ~6 m/s descent; the filter's drag-scale
state absorbs the remaining error). Estimates must arrive for the barometer samples, equal the
offline filter on the same samples, and descend at the rate the logger's own barometric height
shows over the window (within 15 %; the filter's accuracy itself is the estimator's tests' business).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from nodes_harness import Listener, estimator, play, stamp_ns, statuses
from parachute_ros_interfaces.msg import DescentEstimate
from ros_helpers import REPO, cli

from parachute_ros.bag.reader import read_reference, read_samples
from parachute_ros.core.estimation import EstimatorConfig, load_estimator_config
from parachute_ros.core.evaluation.offline import run_offline
from parachute_ros.core.model.system import load_system

pytestmark = [pytest.mark.ros, pytest.mark.slow]

CSV = REPO / "bags/prometheus_telemetrum/source/2022-06-24-serial-5115-flight-0001-TeleMetrum.csv"
SHIPPED = REPO / "bags" / "prometheus_telemetrum"  # the same import, shipped with the repository
SYSTEM_SET = ["canopy.diameter_m=3.5", "store.mass_kg=13.3", "lines.length_m=4.0"]  # 3 + 0.6 + 13.3 = 16.9 kg
START_S, DURATION_S = 163.0, 57.0


def _bag(tmp_path: Path) -> Path:
    if CSV.is_file():
        bag = tmp_path / "prometheus"
        res = cli("import-altos", str(CSV), "--out", str(bag))
        assert res.returncode == 0, res.stderr
        return bag
    if (SHIPPED / "metadata.yaml").is_file():
        return SHIPPED
    pytest.skip("neither the Prometheus CSV nor bags/prometheus_telemetrum is available")


def test_prometheus_descent_rate_live_equals_offline(tmp_path: Path) -> None:
    bag = _bag(tmp_path)
    cfg_path = tmp_path / "estimator.yaml"
    cfg_path.write_text(yaml.safe_dump(EstimatorConfig.defaults().with_updates({"mode": "baro_only"})
                                       .as_ros_parameters()))
    lis = Listener()
    lis.subscribe("/estimate", DescentEstimate)
    lis.subscribe("/diagnostics", DiagnosticArray)
    # the estimate with every odometry (node.estimate_rate_hz 0): the logger's stamps are irregular,
    # some closer than the 20 ms of the default 50 Hz; compared per sample below
    node = estimator(tmp_path / "estimator.log", "-p", f"system_overrides:={SYSTEM_SET!r}",
                     "-p", "node.estimate_rate_hz:=0.0", estimator_yaml=cfg_path)
    try:
        lis.wait_for_publishers(["/estimate"])
        play(bag, "--rate", "6", "--start", repr(START_S), "--duration", repr(DURATION_S), topics=("/baro",))
        lis.wait_for(lambda: len(lis.get("/estimate")) > 600, 30.0, "descent-rate estimates")
        previous = -1
        while len(lis.get("/estimate")) != previous:  # let the node's queue drain
            previous = len(lis.get("/estimate"))
            time.sleep(1.0)
        live = {stamp_ns(m) * 1e-9: (m.descent_rate, m.descent_rate_sigma) for m in lis.get("/estimate")}
        topic = [s for s in statuses(lis.get("/diagnostics"), "descent_estimator: baro topic")
                 if "First message stamp (s)" in s["values"]][-1]["values"]
        first, last = float(topic["First message stamp (s)"]), float(topic["Last message stamp (s)"])
    finally:
        assert node.stop() == 0, node.text()
        lis.close()
    # offline: the same filter on the samples the node received
    window = [s for s in read_samples(bag, imu_topic=None) if first <= s.t <= last]
    cols = run_offline(window, load_system("default", overrides=SYSTEM_SET), load_estimator_config(cfg_path)).columns
    expected = {float(t): (float(v), float(s)) for t, v, s in
                zip(cols["t"], cols["descent_rate"], cols["descent_rate_std"], strict=True)}
    assert len(window) > 650 and len(live) >= 0.97 * len(window)  # an estimate per baro sample
    assert live == expected  # identical samples, identical estimates
    # physics: the mean estimated descent rate equals the logger's barometric height drop rate
    ref = read_reference(bag)
    assert ref is not None
    t = np.array(sorted(live))
    h = np.interp([t[0], t[-1]], ref["t"], ref["height_agl"])
    measured = (h[0] - h[-1]) / (t[-1] - t[0])
    estimated = float(np.mean([live[k][0] for k in t]))
    assert 5.0 < measured < 7.0  # the steady main-canopy descent of SOURCE.md
    # within 15 %: the filter's descent rate, not the logger's, is under test elsewhere (estimator issue)
    assert abs(estimated - measured) < 0.15 * measured
