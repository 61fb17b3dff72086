"""NEES diagnosis of the descent UKF on the seeded synthetic drops of the acceptance tests.

Per case (preset, seed): the summary figures of ``offline.summarize`` (RMS, NEES in band) and,
per state component, the mean normalised squared error mean(e_i^2 / sigma_i^2) after the
convergence time (1 for a consistent filter), the RMS error and the RMS std. The biases are
compared with the drawn sensor errors (accel bias + scale factor x measured specific force).

    PYTHONPATH=. .venv/bin/python benchmarks/nees_diagnosis.py [--seeds 1 2 3 4 5]
        [--presets hemispherical cruciform_4to1] [--set name=value ...] [--components]
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from estimator_data import make_drop  # noqa: E402

from parachute_ros.core.estimator import DescentEstimator, EstimatorConfig  # noqa: E402
from parachute_ros.core.estimator.consistency import fraction_in_band  # noqa: E402
from parachute_ros.core.estimator.offline import run_offline, summarize  # noqa: E402
from parachute_ros.core.measurements import ImuSample  # noqa: E402

COMPONENTS = ("theta", "u", "w", "q", "gyro_bias", "accel_bias_x", "accel_bias_z")


def _states(drop: Any, cfg: EstimatorConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]:
    est = DescentEstimator(drop.filter_system, cfg)
    ts, xs, ps = [], [], []
    for s in drop.samples:
        e = est.process_imu(s) if isinstance(s, ImuSample) else est.process_baro(s)
        if e is not None:
            ts.append(e.t)
            xs.append(est.x)
            ps.append(est.P)
    return np.array(ts), np.array(xs), np.array(ps), list(est.layout.names)


def components(drop: Any, cfg: EstimatorConfig, t_conv: float) -> dict[str, dict[str, float]]:
    t, x, P, names = _states(drop, cfg)
    tr = drop.truth
    truth = {n: np.interp(t, tr["t"], tr[n]) for n in ("theta", "u", "w", "q")}
    # sensor errors as the filter's bias states see them (body axes; the turn-on values)
    truth["gyro_bias"] = np.full(t.size, drop.gyro_bias_body[1])
    truth["accel_bias_x"] = np.full(t.size, drop.accel_bias_body[0])
    truth["accel_bias_z"] = np.full(t.size, drop.accel_bias_body[2])
    sel = t >= t[0] + t_conv
    out = {}
    for n in COMPONENTS:
        i = names.index(n)
        e = (x[:, i] - truth[n])[sel]
        sd = np.sqrt(P[sel, i, i])
        out[n] = {"nse": float(np.mean((e / sd) ** 2)), "rms_err": float(np.sqrt(np.mean(e * e))),
                  "rms_std": float(np.sqrt(np.mean(sd * sd))), "mean_err": float(np.mean(e))}
    k = [names.index(n) for n in ("theta", "u", "w", "q")]
    e4 = np.stack([x[:, i] - truth[n] for i, n in zip(k, ("theta", "u", "w", "q"))], 1)[sel]
    c4 = P[sel][:, k][:, :, k]
    nees = np.einsum("ni,ni->n", e4, np.linalg.solve(c4, e4[..., None])[..., 0])
    # whitened by the Cholesky factor in the order (theta, u, w, q): z_2 is the u error given the
    # theta error, etc.; mean z_i^2 = 1 each for a consistent filter
    z = np.linalg.solve(np.linalg.cholesky(c4), e4[..., None])[..., 0]
    out["cond"] = {n: float(np.mean(z[:, j] ** 2)) for j, n in enumerate(("theta", "u|", "w|", "q|"))}
    ih, iw = names.index("altitude"), names.index("w")
    out["w_given_h"] = {"std": float(np.sqrt(np.mean(P[sel, iw, iw] - P[sel, iw, ih] ** 2 / P[sel, ih, ih]))),
                        "h_err": float(np.sqrt(np.mean((x[sel, ih] - np.interp(t[sel], tr["t"], tr["altitude"])) ** 2))),
                        "h_std": float(np.sqrt(np.mean(P[sel, ih, ih])))}
    iv = names.index("dist_u")
    out["dist_std"] = {"final": [float(np.sqrt(np.mean(x[-200:, iv + k] ** 2 + P[-200:, iv + k, iv + k])))
                                 for k in range(3)]}
    out["nees4"] = {"mean": float(np.mean(nees)), "in_band": fraction_in_band(nees, 4),
                    "below": float(np.mean(nees < 0.4844)), "above": float(np.mean(nees > 11.143))}
    ix, it = names.index("accel_bias_x"), names.index("theta")
    corr = P[sel, ix, it] / np.sqrt(P[sel, ix, ix] * P[sel, it, it])
    out["corr_theta_bx"] = {"mean": float(np.mean(corr))}
    return out


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    ap.add_argument("--presets", nargs="+", default=["hemispherical", "cruciform_4to1"])
    ap.add_argument("--set", action="append", default=[], help="name=value (YAML value)")
    ap.add_argument("--duration", type=float, default=25.0)
    ap.add_argument("--components", action="store_true", help="per-component table too")
    args = ap.parse_args()
    updates = {}
    for item in args.set:
        k, v = item.split("=", 1)
        updates[k] = yaml.safe_load(v)
    cfg = EstimatorConfig.defaults().with_updates(updates) if updates else EstimatorConfig.defaults()
    print("settings:", updates or "defaults")
    print("| case | pitch ° (base) | α ° | descent m/s (base) | lateral m/s | NEES in band | "
          "baro NIS | accel NIS |")
    print("|---|---|---|---|---|---|---|---|")
    fr = []
    for preset in args.presets:
        for seed in args.seeds:
            drop = make_drop(preset, duration_s=args.duration, seed=seed)
            res = run_offline(drop.samples, drop.filter_system, cfg)
            s = summarize(res, drop.truth, convergence_time_s=5.0)
            r, b = s["rms"], s["baseline"]["rms"]
            fr.append(s["nees_in_band_fraction"])
            print(f"| {preset} {seed} | {r['pitch_deg']:.3f} ({b['pitch_deg']:.2f}) | "
                  f"{r['alpha_deg']:.3f} | {r['descent_rate_mps']:.4f} "
                  f"({b['descent_rate_mps']:.3f}) | {r['lateral_velocity_mps']:.4f} | "
                  f"{s['nees_in_band_fraction']:.3f} | {s['nis_in_band_fraction']['baro']:.3f} | "
                  f"{s['nis_in_band_fraction']['accel']:.3f} | resets {s['resets']}",
                  flush=True)
            if args.components:
                c = components(drop, cfg, 5.0)
                print("    " + "  ".join(
                    f"{n}: nse {v['nse']:.2f} err {v['rms_err']:.2e} std {v['rms_std']:.2e} "
                    f"mean {v['mean_err']:+.1e}" for n, v in c.items()
                    if n in COMPONENTS))
                print(f"    nees4 mean {c['nees4']['mean']:.2f} in {c['nees4']['in_band']:.3f} "
                      f"below {c['nees4']['below']:.3f} above {c['nees4']['above']:.3f}; "
                      f"corr(theta, b_x) {c['corr_theta_bx']['mean']:+.3f}", flush=True)
    print(f"min NEES in band {min(fr):.3f}, cases >= 0.8: {sum(f >= 0.8 for f in fr)}/{len(fr)}"
          if fr and all(math.isfinite(f) for f in fr) else fr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
