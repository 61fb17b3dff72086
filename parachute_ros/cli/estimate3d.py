"""``parachute-ros estimate3d BAG``: the 3-D quaternion UKF offline on a bag.

Reads the IMU (``/imu/data``) and barometer (``/baro``) topics, runs the filter of
:mod:`parachute_ros.core.estimation3d` (and the Fusion AHRS baseline on the same samples) and
writes ``estimates.csv`` (tilt, its azimuth, alpha_t, spin rate, descent rate, horizontal air
speed, altitude, vertical wind, orientation quaternion and its covariance) and ``summary.json``
(counts, NIS per sensor, baseline differences; with a 3-D synthetic bag's truth the ``rms``
block and the NEES) into ``--out``. With a phases system file (``phases: {drogue: ..., main: ...}``,
e.g. ``config/systems/firm_jackpot3.yaml``) a real log is estimated phase by phase with the
log's sensor calibration (:mod:`.estimate3d_real`).
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from parachute_ros.bag import topics
from parachute_ros.bag.reader import read_imu_baro_truth
from parachute_ros.cli import estimate3d_real
from parachute_ros.cli.common import add_system_arguments, output_path, system_from_args
from parachute_ros.core.errors import ConfigError
from parachute_ros.core.estimation3d.config import Config3D
from parachute_ros.core.estimation3d.offline import (
    CSV_COLUMNS,
    FALLBACK_STD,
    Inputs3D,
    estimate,
    truth_from_bag,
    variance_from_cov,
)
from parachute_ros.core.model.system import System
from parachute_ros.core.model.system_phases import load_phase_systems


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", help="bag directory (mcap or sqlite3)")
    parser.add_argument("--out", required=True, help="output directory (estimates.csv, summary.json)")
    parser.add_argument("--force", action="store_true", help="overwrite existing outputs")
    add_system_arguments(parser)
    parser.add_argument("--imu-topic", default=topics.IMU_TOPIC)
    parser.add_argument("--baro-topic", default=topics.BARO_TOPIC)
    parser.add_argument("--config", default="{}", metavar="JSON",
                        help="overrides of the filter options (Config3D fields), e.g. '{\"gust_tau_s\": 0.05}'")
    parser.add_argument("--after", type=float, default=5.0, help="s of estimates left out of the RMS (default 5)")
    parser.add_argument("--reference", action="store_true", help="the plain filterpy path (slow)")
    estimate3d_real.add_arguments(parser)


def config_from_json(text: str) -> Config3D:
    try:
        data = json.loads(text)
    except json.JSONDecodeError as err:
        raise ConfigError(f"--config: not JSON ({err.msg}): {text!r}") from err
    if not isinstance(data, dict):
        raise ConfigError(f"--config: expected a JSON object, got {text!r}")
    try:
        cfg = Config3D(**data)
    except TypeError as err:
        raise ConfigError(f"--config: {err}") from err
    cfg.validate()
    return cfg


def write_csv(path: Path, names: tuple[str, ...], cols: dict[str, NDArray[np.float64]]) -> None:
    """``names`` as the header, then one row per sample of the columns, each value ``%.9g``
    (the csv module's dialect: comma separated, CRLF line ends; formatted a row at a time)."""
    row = ",".join(["%.9g"] * len(names)) + "\r\n"
    with path.open("w", newline="", encoding="utf-8") as fh:
        csv.writer(fh).writerow(names)
        fh.writelines(row % values for values in zip(*(cols[c].tolist() for c in names), strict=True))


def run(args: argparse.Namespace) -> int:
    phase_systems: dict[str, System] = {}
    if args.phases != "off":
        system, phase_systems = load_phase_systems(args.system, overrides=list(args.overrides))
    if not phase_systems:
        system = system_from_args(args)
    cfg = config_from_json(args.config)
    out = Path(args.out)
    csv_path = output_path(out / "estimates.csv", force=args.force, what="estimates")
    json_path = output_path(out / "summary.json", force=args.force, what="summary")
    if phase_systems or args.phases == "on":
        if args.reference:
            raise ConfigError("estimate3d: --reference runs the whole bag (give --phases off)")
        return estimate3d_real.run_phased(args, system, phase_systems, cfg, csv_path, json_path)
    imu, baro, raw = read_imu_baro_truth(args.bag, args.imu_topic, args.baro_topic)
    inputs = Inputs3D(
        t_imu=imu.t, accel=np.ascontiguousarray(imu.accel), gyro=np.ascontiguousarray(imu.gyro),
        accel_var=variance_from_cov(imu.accel_cov, FALLBACK_STD["accel"]),
        gyro_var=variance_from_cov(imu.gyro_cov, FALLBACK_STD["gyro"]),
        t_baro=baro.t, pressure=baro.pressure_pa,
        baro_var=np.where(np.isfinite(baro.variance_pa2) & (baro.variance_pa2 > 0.0), baro.variance_pa2,
                          FALLBACK_STD["baro"] ** 2))
    truth = truth_from_bag(raw) if raw is not None else None
    cols, summary, _ = estimate(system, inputs, cfg=cfg, reference=args.reference, truth=truth, after_s=args.after)
    write_csv(csv_path, CSV_COLUMNS, cols)
    summary["bag"] = str(args.bag)
    summary["system"] = system.name
    json_path.write_text(json.dumps(summary, indent=1, default=float) + "\n", encoding="utf-8")
    rms = summary.get("rms")
    print(f"estimate3d: {summary['samples']['estimates']} estimates, {summary['resets']} resets, "
          f"{summary['real_time_factor']:.1f}x real time -> {out}")
    if rms:
        print("  rms after {:g} s: tilt {:.2f} deg, alpha_t {:.2f} deg, descent rate {:.3f} m/s, "
              "horizontal air speed {:.3f} m/s; NEES mean {:.2f} ({} dof)".format(
                  args.after, rms["tilt_deg"], rms["total_alpha_deg"], rms["descent_rate_mps"],
                  rms["horizontal_air_speed_mps"], summary["nees"]["mean"], summary["nees"]["dof"]))
    return 0
