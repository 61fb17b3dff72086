"""``estimate3d`` on a real log, phase by phase (a phases system file, or ``--phases on``).

The same sensor handling and phases as ``estimate`` (:mod:`.estimate_real`, :mod:`.flight`):
the sensors given (``--sensors FILE``: its values, its in-flight noise included) or calibrated
from the log (``--no-calibrate`` to skip): the IMU's per-sample noise of the still segment (the
motion in flight that the model does not predict is model error, set per phase by
:mod:`parachute_ros.core.estimation3d.phased`), the barometer's the larger of the still segment's
and the steady phases' residual (flow on the port is sensor noise), saturation limits, the IMU
mounting applied to every phase's system, the gyro bias removed from the rates;
the flight phases found on the barometer, the IMU and the logger's state. Every steady window is
estimated by a fresh 3-D filter with its phase's system and its noise matched to the phase's
innovations (:mod:`parachute_ros.core.estimation3d.phased`, ``--adaptive-noise off`` to keep the
calibrated noise). Writes ``estimates.csv`` (the steady windows one after the other, ``t`` in the
log's clock, plus ``descent_rate_std_mps``) and ``summary.json`` with the ``flight``,
``sensors`` and per-phase ``phases`` blocks (:mod:`parachute_ros.core.estimation3d.phase_metrics`).
"""

from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from parachute_ros.core.errors import ConfigError
from parachute_ros.core.estimation3d.offline import CSV_COLUMNS, Inputs3D, variance_from_cov

if TYPE_CHECKING:
    from parachute_ros.core.estimation3d.config import Config3D
    from parachute_ros.core.model.system import System

PHASED_COLUMNS = (*CSV_COLUMNS, "descent_rate_std_mps")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--phases", choices=("auto", "on", "off"), default="auto",
                        help="auto (default): phase by phase when the system file is a phases file "
                             "(phases: {drogue: ..., main: ...}), else the whole bag; on: phase by phase "
                             "with the one system; off: the whole bag")
    parser.add_argument("--sensors", help="sensor profile (e.g. written by parachute-ros calibrate): noise, "
                        "ranges, and its calibration section's IMU mounting and gyro bias (phase by phase)")
    parser.add_argument("--no-calibrate", action="store_true",
                        help="phase by phase: do not calibrate the sensors from the log itself")
    parser.add_argument("--adaptive-noise", choices=("off", "phase"), default="phase",
                        help="phase (default): match the model error and the barometer noise to the innovations "
                             "of every steady phase (core/estimation3d/phased.py); off: as configured")
    parser.add_argument("--lever-arm", choices=("off", "phase"), default="off",
                        help="phase: the IMU point is the lever arm about the point the section turns about, "
                             "fitted in every steady phase (core/estimation3d/lever_arm.py); off (default): the "
                             "system file's IMU position")
    parser.add_argument("--port-error", choices=("off", "phase"), default="off",
                        help="off (default): a random-walk barometer offset and white pressure noise; phase: "
                             "the offset is a Gauss-Markov port error whose time constant and std are found in "
                             "every steady phase's pressure (core/estimation3d/port_error.py; docs/estimator3d.md "
                             "'Real logs' says why it is not the default)")


def run_phased(args: argparse.Namespace, system: System, phase_systems: dict[str, System], cfg: Config3D,
               csv_path: Path, json_path: Path) -> int:
    # here, not at the top: a whole-bag ``estimate3d`` never loads the planar filter, the campaign
    # tools, filterpy and SciPy's statistics that the phases and the log calibration need
    from parachute_ros.bag.reader import log_epoch_s, read_series
    from parachute_ros.campaign.bag_estimate import estimator_config
    from parachute_ros.cli.estimate import flight_summary
    from parachute_ros.cli.estimate_real import apply_sensors
    from parachute_ros.cli.flight import detect_flight, in_flight_noise
    from parachute_ros.core.estimation3d.phase_metrics import phase_figures
    from parachute_ros.core.estimation3d.phased import Noise3D, run_phases
    from parachute_ros.core.evaluation.phased import descent_reference
    from parachute_ros.core.simulation.io import strict_dumps

    bag = Path(args.bag)
    series = read_series(bag, imu_topic=args.imu_topic, baro_topic=args.baro_topic)
    t0 = log_epoch_s(bag)
    flight = detect_flight(bag, series)
    if flight is None:
        raise ConfigError(f"estimate3d: no flight phase found in {str(bag)!r} (no apogee, deployment or release "
                          "on its barometer); run it whole with --phases off and a plain system file")
    est_cfg = estimator_config(series, mode="imu_baro")
    names = list(phase_systems)
    sensor_args = argparse.Namespace(param=[], overrides=list(args.overrides), sensors=args.sensors,
                                     no_calibrate=args.no_calibrate)
    series, est_cfg, fixed, sensors_info = apply_sensors(sensor_args, series, est_cfg,
                                                         [system, *phase_systems.values()], None, t0)
    if not args.sensors and not args.no_calibrate:  # the barometer's flow noise in flight is sensor noise
        baro = in_flight_noise(series, flight).get("baro", 0.0)
        if baro > float(est_cfg["baro.noise_std"]):
            est_cfg = est_cfg.with_updates({"baro.noise_std": baro})
            sensors_info["in_flight_noise"] = {"baro.noise_std": baro}
    system, phase_systems = fixed[0], dict(zip(names, fixed[1:], strict=True))
    noise = Noise3D(accel_std=float(est_cfg["accel.noise_std"]), gyro_std=float(est_cfg["gyro.noise_std"]),
                    baro_std=float(est_cfg["baro.noise_std"]),
                    accel_limit_mps2=float(est_cfg["accel.saturation_mps2"]),
                    gyro_limit_rps=float(est_cfg["gyro.saturation_rps"]), spike_pa=float(est_cfg["baro.spike_pa"]))
    imu, b = series.imu, series.baro
    given_var = np.isfinite(b.variance_pa2) & (b.variance_pa2 > 0.0)
    inputs = Inputs3D(t_imu=imu.t, accel=np.ascontiguousarray(imu.accel), gyro=np.ascontiguousarray(imu.gyro),
                      accel_var=variance_from_cov(imu.accel_cov, noise.accel_std),
                      gyro_var=variance_from_cov(imu.gyro_cov, noise.gyro_std), t_baro=b.t, pressure=b.pressure_pa,
                      baro_var=np.where(given_var, b.variance_pa2, noise.baro_std**2))
    parts = run_phases(inputs, flight, system, phase_systems, cfg, noise, adaptive=args.adaptive_noise == "phase",
                       port_error=args.port_error == "phase", lever_arm=args.lever_arm == "phase")
    ref_v = descent_reference(b.t, b.pressure_pa)
    phases = {p.phase.name: phase_figures(p, b.t, ref_v, epoch_s=t0) for p in parts}
    with csv_path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(PHASED_COLUMNS)
        for p in parts:
            cols = {**p.cols, "t": p.cols["t"] - t0}
            for row in zip(*(cols[c] for c in PHASED_COLUMNS), strict=True):
                w.writerow([f"{v:.9g}" for v in row])
    summary: dict[str, Any] = {
        "bag": str(bag), "system": system.name, "t0": t0,
        "samples": {"imu": int(imu.t.size), "baro": int(b.t.size),
                    "estimates": int(sum(p.cols["t"].size for p in parts))},
        "resets": int(sum(p.summary["resets"] for p in parts)),
        "flight": flight_summary(flight, t0), "sensors": sensors_info,
        "sensor_noise_std": {"accel_mps2": noise.accel_std, "gyro_rps": noise.gyro_std, "baro_pa": noise.baro_std},
        "phases": phases,
    }
    json_path.write_text(strict_dumps(summary, indent=1) + "\n", encoding="utf-8")
    print(f"estimate3d {bag} --system {system.name}: {summary['samples']['estimates']} estimates in "
          f"{len(parts)} steady phases, {summary['resets']} resets")
    for name, f in phases.items():
        print(phase_line(name, f))
    print(f"wrote {csv_path.parent}")
    return 0


def _f(v: Any, spec: str) -> str:
    return "-" if v is None else format(v, spec)


def phase_line(name: str, f: dict[str, Any]) -> str:
    nis = f["nis_in_band_fraction"]
    return (f"  {name} {f['steady_s'][0]:.1f}..{f['steady_s'][1]:.1f} s ({f['system']}): resets {f['resets']}, "
            f"NIS in band imu {_f(nis['imu'], '.2f')} baro {_f(nis['baro'], '.2f')}; descent rate median "
            f"{_f(f['descent_rate_median_mps'], '.2f')} m/s, vs 3 s baro derivative "
            f"{_f(f['median_error_mps'], '+.2f')} m/s, 10 s means within 2 sigma "
            f"{_f(f['ten_s_means_within_2sigma_fraction'], '.2f')} ({f['ten_s_blocks']}); tilt median "
            f"{_f(f['tilt_median_deg'], '.1f')} deg, vs AHRS {_f(f['tilt_median_difference_deg'], '+.1f')} deg"
            + port_text(f.get("port_error_from_data"), modelled=f["filter_model_error"]["baro_bias_tau_s"] > 0.0)
            + lever_text(f.get("lever_arm_from_data"), f["imu_point_body_m"]))


def lever_text(lever: dict[str, Any] | None, point: list[float]) -> str:
    """The phase's lever arm as printed (``lever_arm_from_data`` of the phase figures)."""
    if lever is None:
        return ""
    r = ", ".join(f"{v:+.3f}" for v in lever["r_sensor_m"])
    return (f"; lever arm ({r}) m sensor axes ({lever['explained_fraction']:.2f} of the fast specific force), "
            f"IMU point from O {math.hypot(*point):.2f} m")


def port_text(port: dict[str, float] | None, *, modelled: bool) -> str:
    """The phase's port error as printed (``port_error_from_data`` of the phase figures)."""
    if port is None:
        return ""
    return (f"; port error {port['std_pa']:.0f} Pa, tau {port['tau_s']:.2f} s (pressure about a smooth descent "
            f"{port['residual_std_pa']:.0f} Pa, white {port['white_std_pa']:.0f} Pa; "
            f"{'the barometer offset' if modelled else 'not modelled, --port-error phase'})")
