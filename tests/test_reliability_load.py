"""Load: a burst of 5,000 IMU messages at once, and a short soak (60 s of 400 Hz IMU + 50 Hz baro
played at 10x, benchmarks/bench_soak.py runs the 10-minute one).

The node cannot process 4,500 samples/s (a few hundred per second on this machine); what it
cannot process must be dropped *with a counted reason*: every message published is accounted for
as processed, refused, shed for overload (``overload_shed``) or lost before the node
(``lost_before_node``, from the publisher's sequence numbers). Memory and queues stay bounded,
nothing non-finite is published, no exception, and the node estimates again once the load is over.
"""

from __future__ import annotations

import importlib.util
import sys
import time
from pathlib import Path
from typing import Any

import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from estimator_data import make_drop
from nav_msgs.msg import Odometry
from nodes_harness import estimator, stamp_ns, statuses
from reliability_harness import EPOCH_S, Feeder, imu_msg, odometry_is_finite
from ros_helpers import REPO

from parachute_ros.core.estimation import EstimatorConfig
from parachute_ros.core.sensors.samples import ImuSample

pytestmark = [pytest.mark.ros, pytest.mark.slow]
BURST = 5000


def _bench() -> Any:
    spec = importlib.util.spec_from_file_location("bench_soak", REPO / "benchmarks" / "bench_soak.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def _accounted(values: dict[str, str], stream: str) -> int:
    refused = sum(int(v) for k, v in values.items() if k.startswith(f"node_rejected.{stream}."))
    missed = max(0, int(values.get(f"intake.{stream}.first_sequence_number", "1")) - 1)
    return int(values.get(f"samples.{stream}", "0")) + refused + missed


def test_a_burst_of_5000_imu_messages_is_processed_or_dropped_with_a_counted_reason(tmp_path: Path) -> None:
    d = make_drop("default", duration_s=20.0, imu_rate_hz=50.0)
    before = [s for s in d.samples if s.t < 2.0]
    after = [s for s in d.samples if s.t >= 16.0]
    t0 = max(s.t for s in before if isinstance(s, ImuSample))
    template = next(s for s in before if isinstance(s, ImuSample))
    burst = [imu_msg(ImuSample(**{**{k: getattr(template, k) for k in template.__slots__},
                                  "t": t0 + (k + 1) / 400.0})) for k in range(BURST)]
    cfg = tmp_path / "estimator.yaml"
    cfg.write_text(yaml.safe_dump(EstimatorConfig.defaults().as_ros_parameters()))
    feeder = Feeder(depth=BURST)
    feeder.subscribe("/estimate/odometry", Odometry)
    feeder.subscribe("/diagnostics", DiagnosticArray)
    node = estimator(tmp_path / "estimator.log", "-p", "node.diagnostics_period_s:=0.5", sim_time=False,
                     estimator_yaml=cfg)
    try:
        feeder.wait_for_node()
        feeder.replay(before, rate=1.0, clock=False)
        t_burst = time.monotonic()
        for m in burst:
            feeder.publish("/imu/data", m)
        burst_wall = time.monotonic() - t_burst
        n_burst = feeder.published["/imu/data"]
        feeder.wait_for(lambda: _accounted(feeder.last_filter()["values"], "imu") >= n_burst, 30.0,
                        "the burst worked off")
        feeder.replay(after, rate=1.0, clock=False)
        feeder.settle(quiet_s=1.5)
        feeder.wait_for(lambda: _accounted(feeder.last_filter()["values"], "imu") >= feeder.published["/imu/data"],
                        10.0, "every IMU message accounted for")
        alive = node.proc.poll() is None
    finally:
        code = node.stop()
        feeder.close()
    assert alive and code == 0, node.text()
    values = feeder.last_filter()["values"]
    assert _accounted(values, "imu") == feeder.published["/imu/data"]
    assert _accounted(values, "baro") == feeder.published["/baro"]
    dropped = int(values["intake.imu.lost_before_node"]) + int(values["intake.imu.overload_shed"])
    assert burst_wall < 5.0 and dropped > 0  # it could not keep up with the burst: drops, counted
    # the real stamp gap after the burst (the replay resumes at 16 s) may cost its first sample, as
    # any real gap does (stamp_lead.py: a sample far ahead of the filter waits for the next to
    # confirm it); whether it does depends on how far the shed burst left the filter time
    gap_cost = int(values.get("node_rejected.imu.stamp_jump_ahead", "0"))
    assert gap_cost <= 1
    assert int(values["samples.imu"]) + dropped + gap_cost \
        + int(values.get("intake.imu.first_sequence_number", "1")) - 1 == feeder.published["/imu/data"]
    warned = [s for s in statuses(feeder.get("/diagnostics"), "descent_estimator: Filter")
              if s["level"] == 1 and "messages lost before the node" in s["message"]]
    assert warned
    assert values["ordering: held samples now"] == "0" and "exception" not in " ".join(values)
    odo = feeder.get("/estimate/odometry")
    assert odo and all(odometry_is_finite(m) for m in odo)
    late = [m for m in odo if stamp_ns(m) * 1e-9 - EPOCH_S >= 16.0]
    assert len(late) >= 0.95 * len(after)  # estimating again after the burst


def test_short_soak_at_10x_keeps_memory_and_queues_bounded_and_accounts_for_every_message(
        tmp_path_factory: pytest.TempPathFactory) -> None:
    bench = _bench()
    work = tmp_path_factory.mktemp("soak")
    bag = bench.soak_bag(work, minutes=1.0, imu_hz=400.0, baro_hz=50.0)
    f = bench.run_soak(bag, rate=10.0, warmup_s=2.0, log=work / "node.log", verbose=False)
    lines = bench.report(f, rate=10.0)
    print("\n".join(lines))
    assert f.exit_code == 0, (work / "node.log").read_text()
    assert bench.problems(f, rss_limit_mb=10.0) == [], lines
    assert f.published == {"imu": 24001, "baro": 3001}
    assert f.value("intake.imu.lost_before_node") + f.value("intake.imu.overload_shed") > 0  # overload, counted
    held = f.series("ordering: held samples now")
    assert max(held) <= 2000 and held[-1] == 0
    assert max(w for _, w in f.topic_window) <= 5.0 * 4000  # the IMU monitor window: 5 s of messages at most
    # the node now works through its backlog in batches (core/intake/batching.py) and publishes faster than
    # this process's Python monitor takes the messages: its KEEP_LAST reader history drops the oldest
    assert 100 < f.estimates <= f.value("published estimates")
