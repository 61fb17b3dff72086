"""``parachute-ros montecarlo``: seeded synthetic drops on dask.distributed, the consistency study.

Per seed 1..N (``--first-seed`` moves the range) one task on the workers: ``make-bag`` of the
system (variable apparent-mass truth, see ``--apparent-mass``) with the seed's sensor errors,
then ``estimate`` with the system as given (:mod:`parachute_ros.campaign.montecarlo`). The report
(``--out DIR``): ``montecarlo.json`` (settings, per seed NEES mean / in-band fractions / RMS
errors, the ensemble NEES plain and given the recorded sensor draws against its chi-square band,
the RMS spread over the seeds), ``plots/ensemble_nees.png``, and a printed table. The defaults
are the settings of the documented figures (``benchmarks/nees_diagnosis.py --ensemble``):
consumer sensors, 100 Hz IMU, 25 s from 1000 m at 10 deg, statistics after 5 s; the
hemispherical over seeds 1-12 gives the average NEES 2.21 (band 2.56-5.75).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

from parachute_ros.cli.campaign import add_cluster_arguments
from parachute_ros.cli.common import add_system_arguments, output_path
from parachute_ros.core.errors import ConfigError
from parachute_ros.core.simulation.analysis import format_table


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_system_arguments(parser, default="hemispherical")
    parser.add_argument("--seeds", type=int, default=12, help="number of seeds (default 12)")
    parser.add_argument("--first-seed", type=int, default=1, help="first seed (default 1)")
    parser.add_argument("--sensors", default="consumer", help="sensor profile (default consumer)")
    parser.add_argument("--duration", type=float, default=25.0, help="simulated time, s (default 25)")
    parser.add_argument("--imu-rate", type=float, default=100.0, help="IMU rate, Hz (default 100)")
    parser.add_argument("--baro-rate", type=float, default=50.0, help="barometer rate, Hz (default 50)")
    parser.add_argument("--altitude", type=float, default=1000.0, help="release altitude, m MSL (default 1000)")
    parser.add_argument("--initial-pitch-deg", type=float, default=10.0, help="tilt at release, deg (default 10)")
    parser.add_argument("--apparent-mass", choices=("as-is", "table"), default="table",
                        help="truth: table replaces a constant apparent mass (default), as-is keeps it")
    parser.add_argument("--apparent-mass-table", default="illustrative_hemispherical",
                        help="table used with --apparent-mass table")
    parser.add_argument("--config", help="estimator parameters (config/estimator.yaml layout)")
    parser.add_argument("--param", action="append", default=[], metavar="name=value",
                        help="override an estimator parameter (repeatable)")
    parser.add_argument("--convergence-time", type=float, default=5.0,
                        help="statistics after this many s of estimates (default 5)")
    parser.add_argument("--out", required=True, help="output directory")
    parser.add_argument("--force", action="store_true", help="overwrite an existing report")
    parser.add_argument("--keep-bags", action="store_true",
                        help="keep the bags in DIR/bags (a path the workers must see)")
    add_cluster_arguments(parser)


def _f(v: Any) -> float:
    return math.nan if v is None else float(v)


def print_report(doc: dict[str, Any]) -> str:
    rows: list[dict[str, float | str]] = []
    for s in doc["seeds"]:
        if s["error"]:
            rows.append({"seed": str(s["seed"]), "NEES mean": math.nan, "in band": math.nan,
                         "given draws mean": math.nan, "given in band": math.nan, "pitch RMS deg": math.nan,
                         "descent RMS m/s": math.nan, "resets": math.nan, "error": s["error"][:60]})
            continue
        rows.append({"seed": str(s["seed"]), "NEES mean": s["nees_mean"], "in band": s["nees_in_band"],
                     "given draws mean": _f(s["nees_given_draws_mean"]),
                     "given in band": _f(s["nees_given_draws_in_band"]),
                     "pitch RMS deg": s["rms"]["pitch_deg"], "descent RMS m/s": s["rms"]["descent_rate_mps"],
                     "resets": float(s["resets"]), "error": ""})
    lines = [format_table(rows)]
    for key, label in (("nees", ""), ("nees_given_draws", " given the recorded sensor draws")):
        e = doc["ensemble"].get(key)
        if e:
            lines.append(f"Monte Carlo over {e['runs']} runs{label}: average NEES {e['mean']:.2f} (band "
                         f"{e['band'][0]:.2f}-{e['band'][1]:.2f}), in band at {e['in_band_fraction']:.3f} "
                         f"of the {e['samples']} samples, below at {e['below_band_fraction']:.3f}")
    for key, v in doc.get("rms", {}).items():
        lines.append(f"RMS {key}: mean {v['mean']:.4g}, std {v['std']:.3g} (min {v['min']:.4g}, max {v['max']:.4g})")
    return "\n".join(lines)


def plot_ensemble(results: list[dict[str, Any]], doc: dict[str, Any], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from parachute_ros.campaign.ensemble import average_nees

    ok = [r for r in results if not r["error"]]
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 4), gridspec_kw={"width_ratios": [3, 1]})
    e = doc["ensemble"].get("nees")
    if ok and e:
        n = e["samples"]
        t = ok[0]["t"][:n]
        ax.axhspan(*e["band"], color="C2", alpha=0.12, lw=0,
                   label=f"95 % band of the average [{e['band'][0]:.2f}, {e['band'][1]:.2f}]")
        ax.plot(t, average_nees([r["nees"] for r in ok]), lw=0.7, label=f"average NEES (mean {e['mean']:.2f})")
        g = doc["ensemble"].get("nees_given_draws")
        if g:
            ax.plot(t, average_nees([r["nees_given_draws"] for r in ok]), lw=0.7,
                    label=f"given the sensor draws (mean {g['mean']:.2f})")
    ax.set_xlabel("t after the first sample [s]")
    ax.set_ylabel(f"average NEES over θ, u, w, q, {len(ok)} runs [-]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    bx.boxplot([[r["rms"]["pitch_deg"] for r in ok]], tick_labels=["pitch RMS [deg]"]) if ok else None
    bx.grid(True, alpha=0.3)
    fig.suptitle(f"Monte Carlo: {doc['settings']['system']}, seeds {doc['settings']['seeds'][0]}-"
                 f"{doc['settings']['seeds'][-1]}")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def run(args: argparse.Namespace) -> int:
    from parachute_ros.campaign.cluster import map_tasks, open_client
    from parachute_ros.campaign.inputs import digest_of
    from parachute_ros.campaign.manifest import parse_assignments
    from parachute_ros.campaign.montecarlo import DropSettings, SeedTask, report, run_seed, settings_dict, truth_system
    from parachute_ros.core.estimation import load_estimator_config
    from parachute_ros.core.model.system import load_system
    from parachute_ros.core.sensors.models import load_sensor_profile

    if args.seeds < 1:
        raise ConfigError(f"--seeds: must be >= 1, got {args.seeds!r}")
    out = Path(args.out)
    target = output_path(out / "montecarlo.json", force=args.force, what="report")
    params = parse_assignments(args.param, "--param")
    load_estimator_config(args.config).with_updates(params)  # refuse bad parameters before any task
    drop = DropSettings(duration_s=args.duration, imu_rate_hz=args.imu_rate, baro_rate_hz=args.baro_rate,
                        altitude_m=args.altitude, initial_pitch_deg=args.initial_pitch_deg,
                        convergence_time_s=args.convergence_time)
    truth = truth_system(args.system, args.overrides, apparent_mass=args.apparent_mass, table=args.apparent_mass_table)
    system = load_system(args.system, overrides=list(args.overrides))
    profile = load_sensor_profile(args.sensors)
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    keep = (out / "bags").resolve() if args.keep_bags else None
    tasks = [SeedTask(seed=s, truth=truth, system=system, profile=profile, settings=drop, config=args.config,
                      params=params, keep_dir=keep) for s in seeds]
    results: list[dict[str, Any] | None] = [None] * len(tasks)
    with open_client(workers=args.workers, scheduler=args.scheduler) as client:
        keys = [f"montecarlo-seed-{t.seed}-{digest_of(t)[:12]}" for t in tasks]  # unique on a shared scheduler
        for i, result, err in map_tasks(client, run_seed, tasks, keys=keys, desc="montecarlo",
                                        progress=not args.quiet):
            results[i] = result if err is None else {"seed": seeds[i], "error": f"{type(err).__name__}: {err}"}
    done = [r for r in results if r is not None]
    doc = report(done, settings=settings_dict(system=args.system, overrides=args.overrides, sensors=args.sensors,
                                               seeds=seeds, drop=drop, apparent_mass=args.apparent_mass,
                                               table=args.apparent_mass_table, params=params, config=args.config))
    target.write_text(json.dumps(doc, indent=2, default=float) + "\n")
    plot_ensemble(done, doc, out / "plots" / "ensemble_nees.png")
    print(print_report(doc))
    print(f"wrote {target}")
    return 1 if doc["failed"] else 0
