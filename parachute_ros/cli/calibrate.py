"""``parachute-ros calibrate BAG [--out sensors.yaml]``: sensor noise, gyro bias, IMU mounting and
saturation limits from the log itself (:mod:`parachute_ros.core.sensors.calibration`).

Prints each finding with the reason; writes a sensor profile with a ``calibration`` section
(:mod:`parachute_ros.core.sensors.calibration_file`) that ``estimate --sensors`` takes. Refuses (exit 2)
when the log cannot give the noise of a sensor it holds.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from parachute_ros.bag.reader import log_epoch_s, read_series
from parachute_ros.cli.common import output_path
from parachute_ros.core.errors import ConfigError
from parachute_ros.core.sensors.calibration import Calibration, calibrate
from parachute_ros.core.sensors.calibration_file import write_calibration
from parachute_ros.core.sensors.series import SampleSeries


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", help="input bag (directory, .mcap or .db3) with /imu/data and/or /baro")
    parser.add_argument("--out", help="sensors YAML to write (a profile for estimate --sensors)")
    parser.add_argument("--force", action="store_true", help="overwrite an existing --out")


def calibrate_series(series: SampleSeries, *, epoch_s: float = 0.0) -> Calibration:
    """:func:`calibrate` of a series' finite IMU and barometer samples (``epoch_s``: time 0 of
    the log's clock as a stamp)."""
    imu, baro = series.imu, series.baro
    ok_i = np.isfinite(imu.t) & np.all(np.isfinite(imu.accel), axis=1) & np.all(np.isfinite(imu.gyro), axis=1)
    ok_b = np.isfinite(baro.t) & np.isfinite(baro.pressure_pa)
    return calibrate(imu.t[ok_i], imu.accel[ok_i], imu.gyro[ok_i], baro.t[ok_b], baro.pressure_pa[ok_b],
                     epoch_s=epoch_s)


def report(cal: Calibration, *, epoch_s: float = 0.0) -> list[str]:
    """What was found and why, one finding per line (times in the log's clock)."""
    lines = []
    if cal.still_s is not None:
        lines.append(f"still segment: {cal.still_s[0] - epoch_s:.2f} .. {cal.still_s[1] - epoch_s:.2f} s")
    if cal.imu_rate_hz:
        lines.append(f"IMU at {cal.imu_rate_hz:.1f} Hz: accelerometer noise density {cal.accel_density:.3g} "
                     f"(m/s^2)/sqrt(Hz), gyro {cal.gyro_density:.3g} (rad/s)/sqrt(Hz) [{cal.how['imu_noise']}]")
    if cal.gyro_bias_rps is not None:
        b = ", ".join(f"{v:+.3g}" for v in cal.gyro_bias_rps)
        lines.append(f"gyro bias ({b}) rad/s +- {cal.gyro_bias_std_rps:.2g} [{cal.how['gyro_bias']}]")
    if cal.mounting_rpy_deg is not None:
        lines.append(f"mounting: imu.mounting_rpy_deg = {list(cal.mounting_rpy_deg)} [{cal.how['mounting']}]")
    if cal.accel_limit_mps2 is not None:
        lines.append(f"accelerometer saturates at {cal.accel_limit_mps2:.4g} m/s^2 (flat top)")
    if cal.gyro_limit_rps is not None:
        lines.append(f"gyro saturates at {cal.gyro_limit_rps:.4g} rad/s (flat top)")
    if cal.baro_rate_hz:
        lines.append(f"barometer at {cal.baro_rate_hz:.1f} Hz: noise {cal.baro_noise_pa:.3g} Pa per sample "
                     f"[{cal.how['baro_noise']}]")
    lines += [f"note: {n}" for n in cal.notes]
    return lines


def run(args: argparse.Namespace) -> int:
    bag = Path(args.bag)
    out = None if args.out is None else output_path(args.out, force=args.force, what="sensors file")
    series = read_series(bag, missing="skip")
    if not len(series):
        raise ConfigError(f"calibrate: bag {str(bag)!r} has no /imu/data or /baro samples")
    epoch = log_epoch_s(bag)
    cal = calibrate_series(series, epoch_s=epoch)
    print("\n".join(report(cal, epoch_s=epoch)))
    missing = [name for name, present, value in (("IMU", series.imu.t.size > 0, cal.accel_density),
                                                 ("barometer", series.baro.t.size > 0, cal.baro_noise_pa))
               if present and (value is None or not math.isfinite(value))]
    if missing:
        raise ConfigError(f"calibrate: the log cannot tell the noise of the {' and '.join(missing)}; "
                          "nothing written")
    from parachute_ros.cli.flight import detect_flight, in_flight_noise

    flight = detect_flight(bag, series)
    noise = in_flight_noise(series, flight)
    if noise:
        print("in the steady descent phases, per-sample residual std (second differences): "
              + ", ".join(f"{k} {v:.3g}" for k, v in noise.items()) + " (estimate uses the larger of these "
              "and the sensor's own noise)")
    if out is not None:
        write_calibration(out, cal, source=bag.name, in_flight_noise=noise)
        print(f"wrote {out}")
    return 0
