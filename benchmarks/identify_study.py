"""Acceptance study of ``parachute-ros identify`` (issue 19) on synthetic drops with known truth.

Cases: the cruciform 4:1 and ringslot presets, constant apparent mass in truth and filter,
tau in {0, 0.2, 0.4} s (``--taus``), 60 s at 400 + 50 Hz, consumer sensors, seeds 1..N. The truth differs
from the nominal system given to ``identify``: dCN/dalpha x 1.08, CT0 x 0.97, k11 = 1.15,
k33 = 2.3 (set by system overrides, as ``make-bag --set`` does: the equivalent command is printed).
Each drop is simulated and written as a bag (``make_drop_bag``, what ``make-bag`` runs), read
back and identified with the nominal preset as ``--system``. Per run one JSON line
(``runs.jsonl`` in ``--out``; an existing file is resumed). The summary table: median absolute
error (relative for dCN/dalpha, CT0, k33; s for tau) and the fraction of runs whose 1-sigma
interval covers the truth, per case and parameter.

``--filter-set model.pade_order=2`` (repeatable): an estimator parameter of the filter that
``identify`` runs (on top of its identification settings).

``--variable``: the same presets with the variable apparent-mass table in truth (make-bag's
default); the identified constants and the paper's constants (k11 = 1.3, k33 = 2.0, with the
identified dCN/dalpha, CT0, tau) re-simulate the pitch, and their residual RMS against the true
pitch is reported.

    PYTHONPATH=$PWD python benchmarks/identify_study.py --seeds 20 --out /tmp/study
    PYTHONPATH=$PWD python benchmarks/identify_study.py --smoke [--out /tmp/study_smoke]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import shutil
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

PRESETS = ("cruciform_4to1", "ringslot")
TAUS = (0.0, 0.2, 0.4)
TOLERANCE = {"cn_alpha": ("rel", 0.10), "k33": ("rel", 0.15), "ct0": ("rel", 0.03), "tau": ("abs", 0.05)}


def truth_values(nominal: dict[str, float], tau: float) -> dict[str, float]:
    return {"cn_alpha": nominal["cn_alpha"] * 1.08, "ct0": nominal["ct0"] * 0.97, "k11": 1.15,
            "k33": 2.3, "tau": tau}


def _replaced(obj: Any, path: Sequence[str], value: float, item: str) -> Any:
    if not dataclasses.is_dataclass(obj) or not hasattr(obj, path[0]):
        raise SystemExit(f"--sensor-set {item!r}: {type(obj).__name__} has no field {path[0]!r}")
    sub = value if len(path) == 1 else _replaced(getattr(obj, path[0]), path[1:], value, item)
    return dataclasses.replace(obj, **{path[0]: sub})  # type: ignore[type-var]


def sensor_profile(name: str, settings: Sequence[str] = ()) -> Any:
    """The sensor profile ``name`` with ``settings`` (``imu.accel.bias_sigma=0``, dotted field
    paths of :class:`~parachute_ros.core.sensors.models.SensorProfile`, numbers) applied: a
    per-run draw switched off to see whether it is what the reported sigmas miss."""
    from parachute_ros.core.sensors.models import load_sensor_profile

    prof = load_sensor_profile(name)
    for item in settings:
        key, sep, text = item.partition("=")
        path = key.split(".")
        try:
            value = float(text)
        except ValueError as err:
            raise SystemExit(f"--sensor-set {item!r}: expected FIELD.PATH=NUMBER") from err
        if not sep or len(path) < 2:
            raise SystemExit(f"--sensor-set {item!r}: expected FIELD.PATH=NUMBER, e.g. imu.accel.bias_sigma=0")
        prof = _replaced(prof, path, value, item)
    return prof


def filter_updates(settings: Sequence[str]) -> dict[str, Any]:
    """``--filter-set`` items NAME=VALUE (VALUE read as YAML: 2, true, pade) as estimator
    parameter updates, checked against the parameter table."""
    import yaml

    from parachute_ros.core.errors import ConfigError
    from parachute_ros.core.estimation import load_estimator_config

    out: dict[str, Any] = {}
    for item in settings:
        key, sep, text = item.partition("=")
        if not sep or not key:
            raise SystemExit(f"--filter-set {item!r}: expected NAME=VALUE, e.g. model.pade_order=2")
        out[key] = yaml.safe_load(text)
    try:
        load_estimator_config(None).with_updates(out)
    except ConfigError as err:
        raise SystemExit(f"--filter-set: {err}") from err
    return out


def one_run(preset: str, tau: float, seed: int, *, duration: float, variable: bool,
            workdir: Path, sensors: Any = None, filter_set: dict[str, Any] | None = None) -> dict[str, Any]:
    from parachute_ros.bag.reader import read_series, read_truth
    from parachute_ros.bag.synthetic import DropBagOptions, make_drop_bag
    from parachute_ros.core.estimation import load_estimator_config
    from parachute_ros.core.identification.parameters import nominal_values, overrides, system_with
    from parachute_ros.core.identification.run import identify, pitch_rms, resimulate
    from parachute_ros.core.model.system import load_system
    from parachute_ros.core.sensors.models import load_sensor_profile

    nominal = load_system(preset)
    nom = nominal_values(nominal)
    truth = truth_values(nom, tau)
    true_system = system_with(nominal, truth)
    ov = overrides(nominal, truth)
    if variable:
        true_system = load_system(true_system.raw, overrides={
            "apparent_mass": {"model": "table", "table": "illustrative_hemispherical"}})
    bag = workdir / f"{preset}_{tau:g}_{seed}{'_var' if variable else ''}.mcap"
    t0 = time.perf_counter()
    drop = make_drop_bag(true_system, sensors or load_sensor_profile("consumer"), bag,
                         DropBagOptions(duration_s=duration, seed=seed, force=True))
    bag = drop.path
    t_bag = time.perf_counter() - t0
    series = read_series(bag, missing="skip")
    tr = read_truth(bag)
    assert tr is not None
    t0 = time.perf_counter()
    ident = identify([series], nominal, load_estimator_config(None).with_updates(filter_set or {}), slice_points=0,
                     truth_pitch=(tr["t"], tr["theta"]))
    t_id = time.perf_counter() - t0
    fi = ident.fit.fisher
    row: dict[str, Any] = {
        "preset": preset, "tau": tau, "seed": seed, "variable": variable, "truth": truth,
        "make_bag_set": [f"{k}={json.dumps(v)}" for k, v in ov.items()],
        "estimate": ident.fit.values, "std": fi.std, "identifiable": fi.identifiable,
        "nis_per_dimension": ident.fit.nis_sum / ident.fit.dimensions,
        "evaluations": ident.fit.evaluations, "optimizer": ident.fit.optimizer, "start": ident.fit.start,
        "seconds_identify": t_id, "seconds_bag": t_bag,
        "pitch_rms_identified": pitch_rms(ident.pitch, "identified"),
        "pitch_rms_nominal": pitch_rms(ident.pitch, "nominal"),
        # the per-run sensor draws (sensor frame; bias at the first sample)
        "draws": {"accel_bias": drop.imu.accel_bias[0].tolist(), "gyro_bias": drop.imu.gyro_bias[0].tolist(),
                  "accel_scale": drop.imu.accel_scale.tolist(), "gyro_scale": drop.imu.gyro_scale.tolist(),
                  "baro_offset_pa": drop.baro.offset_pa},
    }
    if variable:
        paper = system_with(ident.system, {"k11": 1.3, "k33": 2.0})
        _, _, evs = ident.extra["criterion"].residuals(ident.values)
        p2 = resimulate(evs[0].result.columns, paper, ident.system, skip_s=1.0,
                        truth=(tr["t"], tr["theta"]))
        row["pitch_rms_paper_constants"] = pitch_rms(p2, "nominal")
    shutil.rmtree(bag, ignore_errors=True)
    return row


def summarize(rows: list[dict[str, Any]]) -> str:
    lines = ["| preset | tau s | runs | dCN/da med|rel err| | cover | CT0 | cover | k33 | cover | "
             "k11 | cover | tau med|err| s | cover |", "|---" * 14 + "|"]
    for preset in PRESETS:
        for tau in TAUS:
            sel = [r for r in rows if r["preset"] == preset and r["tau"] == tau and not r["variable"]]
            if not sel:
                continue
            cells = [preset, f"{tau:g}", str(len(sel))]
            for n in ("cn_alpha", "ct0", "k33", "k11", "tau"):
                err, cov = [], []
                for r in sel:
                    t, e, s = r["truth"][n], r["estimate"][n], r["std"][n]
                    if not r["identifiable"][n]:
                        err.append(math.nan)
                        cov.append(False)
                        continue
                    err.append(abs(e - t) if n == "tau" else abs(e - t) / t)
                    cov.append(abs(e - t) <= s)
                med = float(np.nanmedian(err)) if np.any(np.isfinite(err)) else math.nan
                cells += [f"{med:.4f}" if n == "tau" else f"{100 * med:.2f} %", f"{np.mean(cov):.2f}"]
            lines.append("| " + " | ".join(cells) + " |")
    var = [r for r in rows if r["variable"]]
    if var:
        lines += ["", "| variable apparent mass in truth | seed | pitch RMS identified deg | paper constants "
                  "deg | nominal system deg |", "|---|---|---|---|---|"]
        for r in var:
            lines.append(f"| {r['preset']} tau {r['tau']:g} | {r['seed']} | "
                         f"{math.degrees(r['pitch_rms_identified']):.4f} | "
                         f"{math.degrees(r['pitch_rms_paper_constants']):.4f} | "
                         f"{math.degrees(r['pitch_rms_nominal']):.4f} |")
    t = [r["seconds_identify"] for r in rows]
    lines.append(f"\nidentify wall time per 60 s bag: median {np.median(t):.1f} s, max {np.max(t):.1f} s "
                 f"({len(rows)} runs)")
    return "\n".join(lines)


DRAWS = (("accel_bias", 0), ("accel_bias", 2), ("gyro_bias", 1), ("accel_scale", 0), ("accel_scale", 2),
         ("gyro_scale", 1), ("baro_offset_pa", None))


def z_table(rows: list[dict[str, Any]]) -> str:
    """Per case: mean and sd of z = (estimate - truth) / sigma per parameter, the correlation
    over the runs of the relative errors of dCN/dalpha, k33 and k11, and the correlation of the
    dCN/dalpha error with each per-run sensor draw (pitch-plane axes x, z of the accelerometer,
    y of the gyro)."""
    names = ("cn_alpha", "ct0", "k33", "k11", "tau")
    head = ["| preset | tau s | runs |", *(f" z {n} mean/sd |" for n in names),
            " corr(cn_alpha,k33) | corr(cn_alpha,k11) |",
            *(f" r {d}{'' if i is None else 'xyz'[i]} |" for d, i in DRAWS)]
    lines = ["".join(head), "|---" * (3 + len(names) + 2 + len(DRAWS)) + "|"]
    for preset in PRESETS:
        for tau in sorted({r["tau"] for r in rows}):
            sel = [r for r in rows if r["preset"] == preset and r["tau"] == tau and not r["variable"]
                   and all(r["identifiable"][n] for n in names if n in r["identifiable"])]
            if len(sel) < 3:
                continue
            cells = [preset, f"{tau:g}", str(len(sel))]
            for n in names:
                z = np.array([(r["estimate"][n] - r["truth"][n]) / r["std"][n] for r in sel])
                cells.append(f"{np.mean(z):+.2f} / {np.std(z, ddof=1):.2f}")
            rel = {n: np.array([r["estimate"][n] / r["truth"][n] - 1.0 for r in sel])
                   for n in ("cn_alpha", "k33", "k11")}
            cells += [f"{np.corrcoef(rel['cn_alpha'], rel[n])[0, 1]:+.2f}" for n in ("k33", "k11")]
            for d, i in DRAWS:
                if not all("draws" in r for r in sel):
                    cells.append("-")
                    continue
                x = np.array([r["draws"][d] if i is None else r["draws"][d][i] for r in sel])
                ok = np.std(x) > 0
                cells.append(f"{np.corrcoef(rel['cn_alpha'], x)[0, 1]:+.2f}" if ok else "off")
            lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    from tqdm import tqdm

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", help="directory of runs.jsonl and summary.md (required but with --smoke)")
    ap.add_argument("--seeds", type=int, default=20, help="seeds per case (default 20)")
    ap.add_argument("--first-seed", type=int, default=1)
    ap.add_argument("--duration", type=float, default=60.0, help="drop length, s (default 60)")
    ap.add_argument("--variable", type=int, default=1,
                    help="seeds of the variable-apparent-mass comparison per preset (default 1)")
    ap.add_argument("--taus", default="0,0.2,0.4", help="lags of the truth, s (default 0,0.2,0.4)")
    ap.add_argument("--presets", default=",".join(PRESETS), help="canopy presets (default: both)")
    ap.add_argument("--sensors", default="consumer", help="sensor profile of the drops (default consumer)")
    ap.add_argument("--sensor-set", action="append", default=[], metavar="FIELD.PATH=NUMBER",
                    help="override a field of the sensor profile, e.g. imu.accel.bias_sigma=0 "
                         "(repeatable): a per-run draw switched off")
    ap.add_argument("--filter-set", action="append", default=[], metavar="NAME=VALUE",
                    help="estimator parameter of the identifying filter, e.g. model.pade_order=2 "
                         "(repeatable)")
    ap.add_argument("--smoke", action="store_true", help="one short cruciform drop, tau 0.2 s")
    args = ap.parse_args(argv)
    fset = filter_updates(args.filter_set)
    if args.out is None and not args.smoke:
        ap.error("--out is required")
    out = Path(args.out or tempfile.mkdtemp(prefix="identify_study_smoke_"))
    out.mkdir(parents=True, exist_ok=True)
    log = out / "runs.jsonl"
    rows = [json.loads(x) for x in log.read_text().splitlines()] if log.exists() else []
    done = {(r["preset"], r["tau"], r["seed"], r["variable"]) for r in rows}
    if args.smoke:
        jobs = [("cruciform_4to1", 0.2, 1, False)]
        args.duration = 20.0
    else:
        presets = [p for p in args.presets.split(",") if p]
        jobs = [(p, 0.2, s, True) for s in range(args.first_seed, args.first_seed + args.variable)
                for p in presets]
        jobs += [(p, tau, s, False) for s in range(args.first_seed, args.first_seed + args.seeds)
                 for p in presets for tau in (float(x) for x in args.taus.split(","))]
    sensors = sensor_profile(args.sensors, args.sensor_set)
    jobs = [j for j in jobs if j not in done]
    with tempfile.TemporaryDirectory() as tmp, tqdm(total=len(jobs), desc="study", unit="drop") as bar:
        for preset, tau, seed, variable in jobs:
            try:
                row = one_run(preset, tau, seed, duration=args.duration, variable=variable,
                              workdir=Path(tmp), sensors=sensors, filter_set=fset)
            except Exception as err:  # a failed drop is recorded, the study goes on
                print(f"{preset} tau {tau} seed {seed}: {type(err).__name__}: {err}", file=sys.stderr)
                bar.update(1)
                continue
            row["sensors"] = [args.sensors, *args.sensor_set]
            row["filter_set"] = fset
            rows.append(row)
            with log.open("a") as fh:
                fh.write(json.dumps(row) + "\n")
            bar.update(1)
            bar.set_postfix_str(f"{preset} tau {tau:g} seed {seed}: {row['seconds_identify']:.0f} s")
    text = summarize(rows) + "\n\n" + z_table(rows) if rows else "no runs"
    (out / "summary.md").write_text(text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
