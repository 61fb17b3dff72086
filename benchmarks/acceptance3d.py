"""Acceptance figures of the 3-D quaternion UKF on synthetic spinning, coning drops (issue 17).

Cases: consumer IMU at 100 and 400 Hz; spin 0, 90, 360 deg/s; initial coning 15 deg; wind 0, or
5 m/s with 1 m/s turbulence. Per case over ``--seeds`` seeds: the mean of the per-run RMS after
``--after`` s (tilt, alpha_t, descent rate, horizontal air speed), the AHRS baseline's tilt and
descent rate (Fusion AHRS + barometric filter), and the Monte Carlo average NEES (10 dof) with its
95 % band, with the model error of a synthetic drop (``--model-error synthetic``, the default
here: config.SYNTHETIC_MODEL_ERROR) or Config3D's defaults, sized for real descents. Prints a
markdown table; ``--json`` writes the figures (with the per-component NEES, mean(e_i^2 / sigma_i^2)
over the samples and the seeds: 1 each for a consistent filter).

    PYTHONPATH=$PWD python benchmarks/acceptance3d.py --seeds 12 --duration 15 --json out.json
    PYTHONPATH=$PWD python benchmarks/acceptance3d.py --smoke   # one short case, one seed
"""

from __future__ import annotations

import argparse
import json
import math
import time
from typing import Any

import numpy as np

from parachute_ros.core.estimation3d.baseline import ahrs_tilt, baro_rate
from parachute_ros.core.estimation3d.config import SYNTHETIC_MODEL_ERROR, Config3D, canopy_offset
from parachute_ros.core.estimation3d.estimator import Estimator3D
from parachute_ros.core.estimation3d.metrics import evaluate, monte_carlo_nees, truth_at
from parachute_ros.core.estimation3d.run import run_compiled
from parachute_ros.core.estimation3d.synthetic import DropSpec, drop3d
from parachute_ros.core.model.system import load_system
from parachute_ros.core.sensors.models import load_sensor_profile

NEES_COMPONENTS = ("tilt_1", "tilt_2", "p", "q", "r", "u_r", "v_r", "w_r", "altitude", "wind_up")
LIMITS = {"tilt_deg": 1.5, "total_alpha_deg": 3.0, "descent_rate_mps": 0.3, "horizontal_air_speed_mps": 0.5}


def one_run(system_name: str, rate: float, spin: float, wind: float, turb: float, seed: int, duration: float,
            after: float, cfg: dict[str, Any]) -> dict[str, Any]:
    system = load_system(system_name)
    prof = load_sensor_profile("consumer")
    d = drop3d(system, prof, DropSpec(spin_dps=spin, coning_deg=15.0, wind_mps=wind, turbulence_mps=turb,
                                   duration_s=duration), rate_hz=rate, seed=seed)
    est = Estimator3D(system, Config3D(**cfg))
    t0 = time.perf_counter()
    r = run_compiled(est, d.imu.stamps_s, d.imu.accel, d.imu.gyro, d.imu.accel_variance, d.imu.gyro_variance,
                   d.baro.stamps_s, d.baro.pressure_pa, d.baro.variance_pa2)
    wall = time.perf_counter() - t0
    ev = evaluate(r.t, r.x, r.P, d.truth, canopy_offset(est.model), after_s=after)
    # baseline on the same samples
    tilt_b = ahrs_tilt(system, d.imu.stamps_s, d.imu.accel, d.imu.gyro)
    _, rate_b = baro_rate(system, d.baro.stamps_s, d.baro.pressure_pa, np.full(d.baro.stamps_s.size,
                                                                            d.baro.variance_pa2))
    sel = d.imu.stamps_s >= d.imu.stamps_s[0] + after
    tr = truth_at(d.truth, d.imu.stamps_s[sel])
    selb = d.baro.stamps_s >= d.baro.stamps_s[0] + after
    trb = truth_at(d.truth, d.baro.stamps_s[selb])
    base = {"tilt_deg": float(np.degrees(np.sqrt(np.nanmean((tilt_b[sel] - tr["tilt"]) ** 2)))),
            "descent_rate_mps": float(np.sqrt(np.nanmean((rate_b[selb] - trb["descent_rate"]) ** 2)))}
    nis = {k: float(np.nanmean(v)) for k, v in r.nis.items()}
    return {"rms": ev["rms"], "baseline": base, "nees": ev["nees"], "nees_mean": ev["nees_mean"],
            "nees_components": ev["nees_components"],
            "nees_in_band_fraction": ev["nees_in_band_fraction"], "nis_mean": nis,
            "resets": r.counts.resets, "us_per_imu_sample": 1e6 * wall / max(r.counts.imu, 1)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=12)
    ap.add_argument("--first-seed", type=int, default=1)
    ap.add_argument("--duration", type=float, default=15.0)
    ap.add_argument("--after", type=float, default=5.0)
    ap.add_argument("--system", default="default")
    ap.add_argument("--rates", default="100,400")
    ap.add_argument("--spins", default="0,90,360")
    ap.add_argument("--winds", default="0,5")
    ap.add_argument("--model-error", choices=("synthetic", "defaults"), default="synthetic",
                    help="synthetic: config.SYNTHETIC_MODEL_ERROR (the drops' truth is the filter's model); "
                         "defaults: Config3D's, sized for real descents")
    ap.add_argument("--config", default="{}", help="JSON overrides of Config3D (after --model-error)")
    ap.add_argument("--json", default="")
    ap.add_argument("--smoke", action="store_true", help="one 6 s case at 100 Hz, spin 90, one seed")
    a = ap.parse_args()
    cfg = {**(SYNTHETIC_MODEL_ERROR if a.model_error == "synthetic" else {}), **json.loads(a.config)}
    print(f"model error: {a.model_error}, Config3D overrides {cfg}")
    cases = [(float(r), float(s), float(w), 1.0 if float(w) > 0 else 0.0) for r in a.rates.split(",")
             for s in a.spins.split(",") for w in a.winds.split(",")]
    seeds = list(range(a.first_seed, a.first_seed + a.seeds))
    if a.smoke:
        cases, seeds, a.duration, a.after = [(100.0, 90.0, 0.0, 0.0)], [1], 6.0, 2.0
    print("| IMU Hz | spin °/s | wind m/s (turb.) | tilt ° (AHRS) | α_t ° | descent m/s (baro) | horiz. air m/s "
          "| MC NEES (band) | in band | per-run NEES in band | resets | µs/sample |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    out = []
    for rate, spin, wind, turb in cases:
        runs = [one_run(a.system, rate, spin, wind, turb, s, a.duration, a.after, cfg) for s in seeds]
        mean = {k: float(np.mean([r["rms"][k] for r in runs])) for k in runs[0]["rms"]}
        base = {k: float(np.mean([r["baseline"][k] for r in runs])) for k in runs[0]["baseline"]}
        mc = monte_carlo_nees([r["nees"] for r in runs])
        frac = float(np.mean([r["nees_in_band_fraction"] for r in runs]))
        resets = sum(r["resets"] for r in runs)
        us = float(np.median([r["us_per_imu_sample"] for r in runs]))
        ok = {k: mean[k] <= v for k, v in LIMITS.items()}
        ok["tilt_2x_baseline"] = 2.0 * mean["tilt_deg"] <= base["tilt_deg"]
        ok["descent_2x_baseline"] = 2.0 * mean["descent_rate_mps"] <= base["descent_rate_mps"]
        ok["nees_in_band"] = mc["band_lo"] <= mc["mean"] <= mc["band_hi"]
        print(f"| {rate:g} | {spin:g} | {wind:g} ({turb:g}) | {mean['tilt_deg']:.2f} ({base['tilt_deg']:.2f}) | "
              f"{mean['total_alpha_deg']:.2f} | {mean['descent_rate_mps']:.3f} ({base['descent_rate_mps']:.3f}) | "
              f"{mean['horizontal_air_speed_mps']:.3f} | {mc['mean']:.2f} ({mc['band_lo']:.2f}-{mc['band_hi']:.2f}) | "
              f"{mc['in_band_fraction']:.2f} | {frac:.2f} | {resets} | {us:.0f} |", flush=True)
        out.append({"rate_hz": rate, "spin_dps": spin, "wind_mps": wind, "turbulence_mps": turb, "seeds": seeds,
                    "rms_mean": mean, "rms_max": {k: float(np.max([r["rms"][k] for r in runs])) for k in mean},
                    "baseline_mean": base, "monte_carlo_nees": mc, "per_run_nees_in_band": frac,
                    "nees_components_mean": dict(zip(NEES_COMPONENTS, np.mean([r["nees_components"] for r in runs],
                                                                            axis=0).tolist(), strict=True)),
                    "nis_mean": {k: float(np.mean([r["nis_mean"][k] for r in runs])) for k in ("imu", "baro")},
                    "resets": resets, "us_per_imu_sample_median": us, "pass": ok})
    if a.json:
        with open(a.json, "w", encoding="utf-8") as fh:
            json.dump({"config": cfg, "duration_s": a.duration, "after_s": a.after, "cases": out}, fh, indent=1)
    if not math.isfinite(out[0]["rms_mean"]["tilt_deg"]):
        raise SystemExit("non-finite figures")


if __name__ == "__main__":
    main()
