"""NEES diagnosis of the descent UKF on the seeded synthetic drops of the acceptance tests.

Per case (preset, seed): the summary figures of ``offline.summarize`` (RMS, NEES in band, baro and
accelerometer NIS in band). With ``--components``, per state component the mean normalised squared
error mean(e_i^2 / sigma_i^2) after the convergence time (1 for a consistent filter; "nse"), the
RMS error and the RMS std; the NEES split into below / inside / above the 95 % band; and the
correlation of theta with the accelerometer x bias. The bias "truth" is the turn-on draw of the
sensor model (the z bias state also carries the scale factor times g, so its nse is not
meaningful). With ``--model-error``, the rms error of the filter's model accelerations along the
true trajectory (with the apparent-mass constants the filter learned) and the model's
sensitivity to a 10 % change of k11 / k33 there. With ``--gyro-scale``, the q error regressed on
the true q (slope = the effective gyro scale error) next to the drawn scale factor. With
``--conditional``, the NEES conditioned on the run's draws of constants that no measurement
separates (``consistency.conditional_on_draws`` with the sensor model's true values): the gyro
scale (the consider state), then also the barometer offset and the accelerometer x bias; in band
fraction, mean, and the per component nse, i.e. the filter's consistency with those draws taken out.
With ``--ensemble``, the Monte Carlo test over the seeds of each preset (Bar-Shalom et al. 2001,
sec. 5.4.2): the average NEES over the M runs at each sample, M times which is chi-square with
4M dof for a consistent filter; the fraction of samples inside its 95 % band and its mean (plain,
and given the draws). ``parachute-ros montecarlo`` runs the same test as a command, from make-bag
bags on dask workers (``campaign.ensemble.ensemble_nees``, shared with this script).

    PYTHONPATH=. .venv/bin/python benchmarks/nees_diagnosis.py [--seeds 1 2 3 4 5]
        [--presets hemispherical cruciform_4to1] [--set name=value ...]
        [--components] [--model-error] [--gyro-scale] [--conditional] [--ensemble]
        [--start S] [--imu-rate HZ] [--smoke]

``--start S`` feeds the filter from S seconds after the release (a bag that begins mid-descent,
or a reset of the live node); the drop then lasts S + duration and the statistics start 5 s
after the filter's first sample.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from estimator_data import Drop, full_states, make_drop

from parachute_ros.campaign.ensemble import ensemble_nees
from parachute_ros.core.estimation import EstimatorConfig
from parachute_ros.core.estimation.config import CALM_AIR
from parachute_ros.core.estimation.consistency import chi2_band
from parachute_ros.core.evaluation.consistency import conditional_on_draws, fraction_in_band, nees
from parachute_ros.core.evaluation.offline import run_offline, summarize
from parachute_ros.core.model.apparent_mass import ConstantApparentMass
from parachute_ros.core.model.dynamics import ModelParams, accelerations

COMPONENTS = ("theta", "u", "w", "q", "gyro_bias", "accel_bias_x")
KIN4 = ("theta", "u", "w", "q")
T_CONV = 5.0  # s, as in the acceptance tests


def states(drop: Drop, cfg: EstimatorConfig, start_s: float = 0.0
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]:
    """Stamps, full states and covariances after every sample that gave an estimate."""
    return full_states(fed(drop, start_s), drop.filter_system, cfg)


def fed(drop: Drop, start_s: float) -> list[Any]:
    """The drop's samples from ``start_s`` on (half an IMU period of slack for the stamp)."""
    return [s for s in drop.samples if s.t >= start_s - 0.005]


def components(t: np.ndarray, x: np.ndarray, P: np.ndarray, names: list[str],
               drop: Drop) -> dict[str, Any]:
    tr = drop.truth
    truth = {n: np.interp(t, tr["t"], tr[n]) for n in KIN4}
    truth["gyro_bias"] = np.full(t.size, drop.gyro_bias_body[1])
    truth["accel_bias_x"] = np.full(t.size, drop.accel_bias_body[0])
    sel = t >= t[0] + T_CONV
    out: dict[str, Any] = {}
    for n in COMPONENTS:
        i = names.index(n)
        e = (x[:, i] - truth[n])[sel]
        sd = np.sqrt(P[sel, i, i])
        out[n] = (float(np.mean((e / sd) ** 2)), float(np.sqrt(np.mean(e * e))),
                  float(np.sqrt(np.mean(sd * sd))))
    k = [names.index(n) for n in KIN4]
    e4 = np.stack([x[:, i] - truth[n] for i, n in zip(k, KIN4, strict=True)], 1)[sel]
    c4 = P[sel][:, k][:, :, k]
    nees = np.einsum("ni,ni->n", e4, np.linalg.solve(c4, e4[..., None])[..., 0])
    lo, hi = chi2_band(4)
    out["nees"] = (float(np.mean(nees)), float(np.mean(nees < lo)), fraction_in_band(nees, 4),
                   float(np.mean(nees > hi)))
    ix, it = names.index("accel_bias_x"), names.index("theta")
    out["corr"] = float(np.mean(P[sel, ix, it] / np.sqrt(P[sel, ix, ix] * P[sel, it, it])))
    return out


DRAWS = ("gyro_scale", "baro_bias", "accel_bias_x")  # per-run constants with a known truth


def draw_truth(drop: Drop, t: np.ndarray) -> dict[str, np.ndarray]:
    """True values at the stamps ``t`` of the per-run draws in the filter's states (the
    accelerometer bias with its random walk, the others constant)."""
    ones = np.ones_like(t)
    bias = (np.interp(t, drop.truth["t"], drop.accel_bias_x_path) if drop.accel_bias_x_path is not None
            else drop.accel_bias_body[0] * ones)
    return {"gyro_scale": drop.gyro_scale_pitch * ones, "baro_bias": drop.baro_offset_pa * ones,
            "accel_bias_x": bias}


def kin_errors(t: np.ndarray, x: np.ndarray, P: np.ndarray, names: list[str], drop: Drop,
               given: tuple[str, ...] = ()) -> tuple[np.ndarray, np.ndarray]:
    """(theta, u, w, q) errors (N, 4) and covariances (N, 4, 4) after the convergence time,
    conditioned on the true values of the states ``given`` (``consistency.conditional_on_draws``)."""
    tr = drop.truth
    sel = t >= t[0] + T_CONV
    k = [names.index(n) for n in KIN4]
    e = np.stack([x[:, i] - np.interp(t, tr["t"], tr[n]) for i, n in zip(k, KIN4, strict=True)], 1)[sel]
    c = P[sel][:, k][:, :, k]
    m = [names.index(n) for n in given if n in names]
    if m:
        truth = draw_truth(drop, t[sel])
        dc = np.stack([truth[names[i]] for i in m], axis=1) - x[sel][:, m]
        e, c = conditional_on_draws(e, c, P[sel][:, k][:, :, m], P[sel][:, m][:, :, m], dc)
    return e, c


def conditional(t: np.ndarray, x: np.ndarray, P: np.ndarray, names: list[str], drop: Drop,
                given: tuple[str, ...]) -> tuple[float, float, list[float]]:
    """(in-band fraction, mean NEES, per-component nse) given the drawn constants ``given``."""
    e, c = kin_errors(t, x, P, names, drop, given)
    n = nees(e, c)
    return (fraction_in_band(n, 4), float(np.mean(n)),
            [float(np.mean(e[:, j] ** 2 / c[:, j, j])) for j in range(4)])


def ensemble(runs: list[tuple[np.ndarray, np.ndarray]]) -> tuple[float, float, int]:
    """Monte Carlo NEES test over M runs (``campaign.ensemble.ensemble_nees``, what
    ``parachute-ros montecarlo`` reports): (fraction of samples whose average NEES lies in the 95 %
    band of chi2(4M) / M, mean of the average NEES, M); runs truncated to a common length."""
    e = ensemble_nees([nees(err, cov) for err, cov in runs], dof=4)
    return e.in_band_fraction, e.mean, e.runs


def learned_k(x: np.ndarray, names: list[str], drop: Drop) -> tuple[float, float]:
    am = drop.filter_system.apparent_mass
    assert isinstance(am, ConstantApparentMass)
    i = names.index("log_k11")
    return am.k11 * math.exp(float(x[-1, i])), am.k33 * math.exp(float(x[-1, i + 1]))


def model_error(drop: Drop, k11: float, k33: float) -> tuple[np.ndarray, np.ndarray]:
    """RMS (u', w', q') error of the constant-k model along the truth (t >= 5 s) and the rms
    change of the model accelerations there when k11 or k33 changes by 10 % (in quadrature)."""
    c = drop.truth
    sel = c["t"] >= T_CONV
    k55 = drop.filter_system.apparent_mass.reference_coefficients()[2]

    def acc(a: float, b: float) -> np.ndarray:
        am = ConstantApparentMass(k11=a, k33=b, k55=k55, label="learned")
        r = accelerations(ModelParams.from_system(replace(drop.filter_system, apparent_mass=am)),
                          c["theta"][sel], c["u"][sel], c["w"][sel], c["q"][sel],
                          c["altitude"][sel])
        return np.array([r.u_dot, r.w_dot, r.q_dot])

    a0 = acc(k11, k33)
    true = np.array([c["u_dot"][sel], c["w_dot"][sel], c["q_dot"][sel]])
    sens = np.hypot(acc(1.1 * k11, k33) - a0, acc(k11, 1.1 * k33) - a0)
    return np.sqrt(np.mean((a0 - true) ** 2, 1)), np.sqrt(np.mean(sens**2, 1))


def gyro_scale(t: np.ndarray, x: np.ndarray, P: np.ndarray, drop: Drop
               ) -> tuple[float, float, float, float]:
    """(slope of the q error on the true q, drawn pitch-axis scale, residual rms, rms std)."""
    sel = t >= t[0] + T_CONV
    q = np.interp(t, drop.truth["t"], drop.truth["q"])[sel]
    qd = np.interp(t, drop.truth["t"], drop.truth["q_dot"])[sel]
    e = x[sel, 4] - q
    a = np.stack([q, qd, np.ones_like(q)], 1)
    coef, *_ = np.linalg.lstsq(a, e, rcond=None)
    return (float(coef[0]), drop.gyro_scale_pitch, float(np.sqrt(np.mean((e - a @ coef) ** 2))),
            float(np.sqrt(np.mean(P[sel, 4, 4]))))


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    ap.add_argument("--presets", nargs="+", default=["hemispherical", "cruciform_4to1"])
    ap.add_argument("--set", action="append", default=[], help="name=value (YAML value)")
    ap.add_argument("--duration", type=float, default=25.0)
    ap.add_argument("--components", action="store_true")
    ap.add_argument("--model-error", action="store_true")
    ap.add_argument("--gyro-scale", action="store_true")
    ap.add_argument("--conditional", action="store_true", help="NEES given the drawn gyro scale")
    ap.add_argument("--ensemble", action="store_true", help="Monte Carlo NEES over the seeds")
    ap.add_argument("--start", type=float, default=0.0, help="s after release")
    ap.add_argument("--imu-rate", type=float, default=100.0, help="Hz")
    ap.add_argument("--smoke", action="store_true", help="one seed, one preset, 5 s (CI)")
    args = ap.parse_args()
    if args.smoke:  # every analysis once, on one short drop
        args.seeds, args.presets, args.duration = args.seeds[:1], args.presets[:1], 8.0
        args.components = args.model_error = args.gyro_scale = args.conditional = True
        args.ensemble = True
    updates = {}
    for item in args.set:
        k, v = item.split("=", 1)
        updates[k] = yaml.safe_load(v)
    cfg = EstimatorConfig.defaults().with_updates({**CALM_AIR, **updates})  # calm-air drops
    print("settings:", updates or "defaults")
    print("| case | pitch ° (base) | α ° | descent m/s (base) | lateral m/s | NEES in band | "
          "baro NIS | accel NIS |")
    print("|---|---|---|---|---|---|---|---|")
    fr = []
    for preset in args.presets:
        mc: list[tuple[np.ndarray, np.ndarray]] = []
        mc_given: list[tuple[np.ndarray, np.ndarray]] = []
        for seed in args.seeds:
            drop = make_drop(preset, duration_s=args.start + args.duration, seed=seed,
                             imu_rate_hz=args.imu_rate)
            res = run_offline(fed(drop, args.start), drop.filter_system, cfg)
            s = summarize(res, drop.truth, convergence_time_s=T_CONV)
            r, b = s["rms"], s["baseline"]["rms"]
            fr.append(s["nees_in_band_fraction"])
            print(f"| {preset} {seed} | {r['pitch_deg']:.3f} ({b['pitch_deg']:.2f}) | "
                  f"{r['alpha_deg']:.3f} | {r['descent_rate_mps']:.4f} "
                  f"({b['descent_rate_mps']:.3f}) | {r['lateral_velocity_mps']:.4f} | "
                  f"{s['nees_in_band_fraction']:.3f} | {s['nis_in_band_fraction']['baro']:.3f} | "
                  f"{s['nis_in_band_fraction']['accel']:.3f} | resets {s['resets']}",
                  flush=True)
            if not (args.components or args.model_error or args.gyro_scale or args.conditional
                    or args.ensemble):
                continue
            t, x, P, names = states(drop, cfg, args.start)
            if args.ensemble:
                mc.append(kin_errors(t, x, P, names, drop))
                mc_given.append(kin_errors(t, x, P, names, drop, DRAWS))
            if args.conditional:
                for given in (("gyro_scale",), DRAWS):
                    f, m, nse = conditional(t, x, P, names, drop, given)
                    print(f"    given the drawn {', '.join(given)}: NEES in band {f:.3f}, mean {m:.2f}, nse "
                          + " ".join(f"{n} {v:.2f}" for n, v in zip(KIN4, nse, strict=True)))
            if args.components:
                c = components(t, x, P, names, drop)
                print("    nse / rms err / rms std: " + "  ".join(
                    f"{n} {c[n][0]:.2f} / {c[n][1]:.2e} / {c[n][2]:.2e}" for n in COMPONENTS))
                m = c["nees"]
                print(f"    NEES mean {m[0]:.2f}, below band {m[1]:.3f}, in {m[2]:.3f}, above "
                      f"{m[3]:.3f}; corr(theta, accel_bias_x) {c['corr']:+.3f}")
            if args.model_error:
                k11, k33 = learned_k(x, names, drop)
                err, sens = model_error(drop, k11, k33)
                print(f"    learned k11 {k11:.2f} k33 {k33:.2f}: model error rms (u', w', q') "
                      f"{np.array2string(err, precision=4)}, sensitivity to 10 % of k "
                      f"{np.array2string(sens, precision=4)}")
            if args.gyro_scale:
                g = gyro_scale(t, x, P, drop)
                print(f"    q error slope on q {g[0]:+.4f} (drawn gyro scale {g[1]:+.4f}), "
                      f"residual {g[2]:.2e} rad/s, filter std {g[3]:.2e}")
        for label, runs in (("", mc), (f" given the drawn {', '.join(DRAWS)}", mc_given)):
            if runs:
                f, m, n = ensemble(runs)
                lo, hi = chi2_band(4 * n)
                print(f"  {preset}: Monte Carlo over {n} runs{label}: average NEES {m:.2f} (band "
                      f"{lo / n:.2f}-{hi / n:.2f}), in band at {f:.3f} of the samples")
    ok = sum(f >= 0.8 for f in fr)
    print(f"min NEES in band {min(fr):.3f}, cases >= 0.8: {ok}/{len(fr)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
