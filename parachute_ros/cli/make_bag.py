"""``parachute-ros make-bag``: simulate a drop test and write it as a rosbag2 (mcap or sqlite3).

Apparent mass: drops are simulated with variable apparent mass by default (``--apparent-mass
table``): a system file with constant coefficients (e.g. ``cruciform_4to1``) has them replaced by
the table ``--apparent-mass-table`` (default: the illustrative hemispherical table), so that a
filter with constant coefficients meets an imperfect model. ``--apparent-mass as-is`` simulates
the system file as given.
"""

from __future__ import annotations

import argparse

from parachute_ros.bag.synthetic import DropBagOptions, make_drop_bag
from parachute_ros.bag.topics import SYNTHETIC_EPOCH_NS
from parachute_ros.campaign.montecarlo import truth_system
from parachute_ros.cli.common import add_bag_output_arguments, add_system_arguments, print_bag_written
from parachute_ros.cli.simulate import add_3d_arguments
from parachute_ros.core.model.system import System
from parachute_ros.core.sensors.models import load_sensor_profile


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_system_arguments(parser)
    add_bag_output_arguments(parser)
    parser.add_argument("--duration", type=float, default=60.0, help="simulated time, s (default 60)")
    parser.add_argument("--altitude", type=float, default=1000.0, help="release altitude, m MSL (default 1000)")
    parser.add_argument("--initial-pitch-deg", type=float, default=10.0, help="tilt at release, deg (default 10)")
    parser.add_argument("--still", type=float, default=0.0, dest="still_s",
                        help="s of the store hanging still at the release altitude before release "
                             "(a pad or crane segment, t < 0; default 0)")
    parser.add_argument("--imu-rate", type=float, help="IMU rate, Hz (default: the sensor profile's, 400)")
    parser.add_argument("--baro-rate", type=float, help="barometer rate, Hz (default: the sensor profile's, 50)")
    parser.add_argument("--truth-rate", type=float, default=100.0,
                        help="rate of the /truth/* topics, Hz; must divide the IMU rate (default 100)")
    parser.add_argument("--sensors", default="consumer",
                        help="sensor profile YAML or preset in config/sensors: consumer, tactical, ideal "
                             "(default consumer)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the sensor-error random draws (default 0)")
    parser.add_argument("--epoch", type=float, default=SYNTHETIC_EPOCH_NS / 1e9,
                        help="time stamp of simulation time 0, s since 1970 (default 1700000000)")
    parser.add_argument("--apparent-mass", choices=("as-is", "table"), default="table",
                        help="table: variable apparent mass (a constant model is replaced by the table); "
                             "as-is: the system file's model (default table)")
    parser.add_argument("--apparent-mass-table", default="illustrative_hemispherical",
                        help="table used with --apparent-mass table (config/apparent_mass)")
    add_3d_arguments(parser)


def system_for(args: argparse.Namespace) -> System:
    return truth_system(args.system, list(args.overrides), apparent_mass=args.apparent_mass,
                        table=args.apparent_mass_table)


def run(args: argparse.Namespace) -> int:
    system = system_for(args)
    profile = load_sensor_profile(args.sensors)
    options = DropBagOptions(
        duration_s=args.duration, altitude_m=args.altitude, initial_pitch_deg=args.initial_pitch_deg,
        imu_rate_hz=args.imu_rate, baro_rate_hz=args.baro_rate, truth_rate_hz=args.truth_rate, seed=args.seed,
        still_s=args.still_s,
        epoch_ns=round(args.epoch * 1e9), storage=args.storage, force=args.force, compress=not args.no_compress,
        spin_rate_dps=args.spin_rate_dps, coning_deg=args.coning_deg, wind_mps=args.wind_mps,
        wind_direction_deg=args.wind_direction_deg, turbulence_mps=args.turbulence_mps,
    )
    bag = make_drop_bag(system, profile, args.out, options)
    sim = bag.simulation
    print(f"system {system.name!r} ({system.apparent_mass.label}), sensors {profile.name!r} "
          f"({profile.imu.name} + {profile.baro.name}), seed {args.seed}")
    print(f"simulated {float(sim.t[-1]):.2f} s from {args.altitude:g} m: final descent rate "
          f"{float(sim['descent_rate'][-1]):.3f} m/s, pitch {float(sim['theta'][-1]):.4f} rad"
          + (" (ground reached)" if sim.hit_ground else ""))
    print_bag_written(bag.path, bag.counts, storage=args.storage, size_bytes=bag.size_bytes)
    return 0
