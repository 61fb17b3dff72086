"""Live replay through both nodes (issue 6): counts, latency, stability recomputation time.

    .venv/bin/python benchmarks/bench_nodes_replay.py [--duration 20] [--rates 1 2] [--imu-hz 100] [--smoke]

For each rate: a synthetic drop of the default system (consumer sensors) is played with /clock
through ``descent_estimator`` and ``stability_margins`` (``parachute-ros up`` machinery, own
processes, a random ROS_DOMAIN_ID with localhost discovery, no IMU shedding) and recorded; the
figures come from the recording: estimates published vs samples in the bag, samples lost before
the node, the node's latency from message receipt to publication (mean / max, its diagnostics),
the number of stability reports and the largest analysis time.
"""

from __future__ import annotations

import argparse
import os
import random
import sys
import tempfile
import time
from pathlib import Path

import yaml

from parachute_ros.bag.messages import deserialize
from parachute_ros.bag.reader import read_raw, read_samples
from parachute_ros.bag.synthetic import DropBagOptions, make_drop_bag
from parachute_ros.core.estimation import EstimatorConfig
from parachute_ros.core.model.system import load_system
from parachute_ros.core.paths import config_dir
from parachute_ros.core.sensors.models import load_sensor_profile
from parachute_ros.ros import recording
from parachute_ros.ros.launcher import Pipeline, PipelineOptions


def _last_values(bag: Path, prefix: str) -> dict[str, str]:
    raw = read_raw(bag, {"/diagnostics": "diagnostic_msgs/msg/DiagnosticArray"})
    out: dict[str, str] = {}
    for data in raw.get("/diagnostics", (None, []))[1]:
        for st in deserialize(data, "diagnostic_msgs/msg/DiagnosticArray").status:
            if st.name.startswith(prefix):
                out = {kv.key: kv.value for kv in st.values}
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=20.0, help="bag length, s (default 20)")
    ap.add_argument("--rates", type=float, nargs="+", default=[1.0, 2.0], help="replay rates (default 1 2)")
    ap.add_argument("--imu-hz", type=float, default=100.0)
    ap.add_argument("--baro-hz", type=float, default=25.0)
    ap.add_argument("--smoke", action="store_true", help="seconds-long run on small inputs (CI)")
    args = ap.parse_args()
    if args.smoke:
        args.duration, args.rates = min(args.duration, 3.0), [4.0]
    os.environ.setdefault("ROS_DOMAIN_ID", str(random.SystemRandom().randint(1, 100)))
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    work = Path(tempfile.mkdtemp(prefix="bench_nodes_"))
    bag = work / "drop"
    make_drop_bag(load_system("default"), load_sensor_profile("consumer"), bag,
                  DropBagOptions(duration_s=args.duration, imu_rate_hz=args.imu_hz, baro_rate_hz=args.baro_hz))
    samples = len(read_samples(bag))
    shipped = config_dir() / "estimator.yaml"
    est_yaml = shipped if shipped.is_file() else work / "estimator.yaml"
    if not shipped.is_file():
        est_yaml.write_text(yaml.safe_dump(EstimatorConfig.defaults().as_ros_parameters()))
    node_yaml = work / "node.yaml"  # the shipped node parameters, without shedding
    doc = yaml.safe_load((config_dir() / "estimator_node.yaml").read_text())
    doc["/**/descent_estimator"]["ros__parameters"].setdefault("node", {})["max_backlog_s"] = 0.0
    node_yaml.write_text(yaml.safe_dump(doc))
    print(f"bag: {args.duration:g} s, IMU {args.imu_hz:g} Hz, baro {args.baro_hz:g} Hz: {samples} samples")
    print(f"{'rate':>5} {'wall s':>7} {'estimates':>10} {'lost':>6} {'lat mean ms':>12} {'lat max ms':>11} "
          f"{'reports':>8} {'analysis max ms':>16}")
    failed = 0
    for rate in args.rates:
        live = work / f"live_{rate:g}"
        t0 = time.monotonic()
        code = Pipeline(PipelineOptions(bag=str(bag), rate=rate, record=str(live), force=True,
                                        estimator_params=[str(est_yaml), str(node_yaml)], quiet=True),
                        out=open(os.devnull, "w")).run()  # noqa: SIM115
        wall = time.monotonic() - t0
        failed += code != 0
        est = recording.read_estimates(live)
        f = _last_values(live, "descent_estimator: Filter")
        s = _last_values(live, "stability_margins: pitch stability at the current")
        lost = sum(int(v) for k, v in f.items() if k.startswith("node_rejected."))
        print(f"{rate:5g} {wall:7.1f} {est['t'].size if 't' in est else 0:>10d} {lost:>6d} "
              f"{float(f.get('latency mean (ms)', 'nan')):12.1f} {float(f.get('latency max (ms)', 'nan')):11.1f} "
              f"{len(recording.read_reports(live)):>8d} {float(s.get('compute time max (ms)', 'nan')):16.1f}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
