"""Outputs of ``parachute-ros identify``: identified.yaml, identification.json, report.md, PNGs."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from parachute_ros.core.identification.parameters import PARAMETERS
from parachute_ros.core.identification.run import Identification, pitch_rms


def document(ident: Identification, margins: dict[str, Any], altitude_m: float, *,
             segments: dict[str, Any] | None, bags: list[str]) -> dict[str, Any]:
    f = ident.fit
    fi = f.fisher
    params = {}
    for n in ident.names:
        ok = fi.identifiable[n]
        params[n] = {"value": f.values[n] if ok else None, "std": fi.std[n] if ok else None,
                     "identifiable": ok, "unit": PARAMETERS[n].unit, "start": f.start[n],
                     "nominal": ident.nominal[n], "reason": fi.reasons.get(n, "")}
    corr = {a: {b: (float(fi.correlation[i, j]) if np.isfinite(fi.correlation[i, j]) else None)
                for j, b in enumerate(ident.names)} for i, a in enumerate(ident.names)}
    pitch = {k: pitch_rms(ident.pitch, k) for k in ("identified", "nominal")} if ident.pitch else {}
    doc: dict[str, Any] = {
        "bags": bags, "parameters": params, "correlation": corr,
        # the innovations' Gaussian log-likelihood without its log det S term: -sum NIS / 2
        "log_likelihood": -f.cost,
        "samples": f.counts,
        "nis_per_dimension": f.nis_sum / f.dimensions,
        "covariance_scale": fi.scale,
        "fisher": {"rank": fi.rank, "condition_number": fi.condition_number,
                   "information": fi.information.tolist(), "coordinates":
                   {n: "ln" if PARAMETERS[n].log else "value" for n in ident.names}},
        "consider": f.consider,
        "tau_start_profile": f.tau_profile, "slices": ident.slices,
        "margins": {"altitude_m": altitude_m, **margins},
        "pitch_residual_rms_rad": pitch,
        "pitch_measured_from": ("truth" if ident.pitch and ident.pitch["measured_source"][0] == 1.0
                                else "filter estimate"),
        "decimation": ident.decimation, "evaluations": f.evaluations, "optimizer": f.optimizer,
        "identified_values": ident.values,
        # steady descent rate of the identified and nominal systems against the barometer's
        "descent_rate": ident.extra.get("descent"),
    }
    if segments is not None:
        doc["tau_per_segment"] = segments
    return doc


def write_outputs(out: Path, ident: Identification, margins: dict[str, Any], altitude_m: float, *,
                  segments: dict[str, Any] | None, plots: bool, bags: list[str]) -> dict[str, Any]:
    out.mkdir(parents=True, exist_ok=True)
    doc = document(ident, margins, altitude_m, segments=segments, bags=bags)
    raw = dict(ident.system.raw)
    raw["name"] = f"{ident.system.name}_identified"
    raw["description"] = "identified by parachute-ros identify from " + ", ".join(bags)
    (out / "identified.yaml").write_text(yaml.safe_dump(to_json(raw), sort_keys=False))
    dump(out / "identification.json", doc)
    figs = _plots(out, ident, doc) if plots else []
    (out / "report.md").write_text(report_markdown(doc, figs))
    return doc


def _fmt(v: Any, digits: int = 4) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return f"{v:.{digits}g}" if isinstance(v, float | int) else str(v)


def report_markdown(doc: dict[str, Any], figs: list[str]) -> str:
    lines = ["# Identification report", "", "Bags: " + ", ".join(doc["bags"]), "",
             "## Estimates (1 sigma)", "", "| parameter | estimate | std | start | nominal | identifiable |",
             "|---|---|---|---|---|---|"]
    for n, p in doc["parameters"].items():
        ident = "yes" if p["identifiable"] else f"**no**: {p['reason']}"
        lines.append(f"| {n} ({p['unit']}) | {_fmt(p['value'], 5)} | {_fmt(p['std'], 2)} | "
                     f"{_fmt(p['start'])} | {_fmt(p['nominal'])} | {ident} |")
    fi = doc["fisher"]
    lines += ["", f"Fisher information: rank {fi['rank']} of {len(doc['parameters'])}, condition number "
              f"of the normalised matrix {_fmt(fi['condition_number'], 3)}; covariance scale "
              f"{_fmt(doc['covariance_scale'], 3)} (NIS per dimension {_fmt(doc['nis_per_dimension'], 3)}). "
              f"Log-likelihood (without log det S) {_fmt(doc['log_likelihood'], 8)} over "
              f"{sum(doc['samples'].values())} innovations ({doc['samples']}).", "",
              "## Correlations", "", "| | " + " | ".join(doc["correlation"]) + " |",
              "|---" * (len(doc["correlation"]) + 1) + "|"]
    for a, row in doc["correlation"].items():
        lines.append(f"| {a} | " + " | ".join(_fmt(v, 2) for v in row.values()) + " |")
    m = doc["margins"]
    lines += ["", f"## Stability margins of the identified system (altitude {m['altitude_m']:.0f} m)", "",
              "| figure | value | std (linearised) | mean (sampled) | std (sampled) |", "|---|---|---|---|---|"]
    for k, v in m.items():
        if isinstance(v, dict):
            lines.append(f"| {k} | {_fmt(v['value'])} | {_fmt(v['std_linearized'], 2)} | "
                         f"{_fmt(v['mean_sampled'])} | {_fmt(v['std_sampled'], 2)} |")
    lines.append(f"\nStable in {_fmt(m.get('stable_fraction'), 3)} of the parameter draws.")
    pr = doc["pitch_residual_rms_rad"]
    if pr:
        lines += ["", "## Re-simulated pitch", "",
                  f"Residual RMS against the measured pitch ({doc['pitch_measured_from']}): identified "
                  f"{_fmt(math.degrees(pr['identified']) if pr['identified'] is not None else None)} deg, "
                  f"nominal {_fmt(math.degrees(pr['nominal']) if pr['nominal'] is not None else None)} deg."]
    d = doc.get("descent_rate")
    if d:
        lines += ["", "## Steady descent rate", "",
                  f"Median of the 3 s barometric-derivative descent rate over the fitted samples "
                  f"{d['measured_mps']:.3f} m/s, their mean rate (altitude slope) {d['mean_rate_mps']:.3f} m/s "
                  f"(mean altitude {d['altitude_m']:.0f} m); steady descent of the identified system "
                  f"{d['identified_mps']:.3f} m/s ({100 * d['identified_error']:+.1f} % against the median, "
                  f"{100 * d['identified_error_mean_rate']:+.1f} % against the mean rate), of the "
                  f"nominal system {d['nominal_mps']:.3f} m/s ({100 * d['nominal_error']:+.1f} %); trim angle of "
                  f"attack {d['trim_alpha_deg']:.1f} deg."]
    seg = doc.get("tau_per_segment")
    if seg:
        lines += ["", "## tau per segment", "", "| segment | t0 s | t1 s | amplitude deg | frequency rad/s "
                  "| tau s | std s |", "|---|---|---|---|---|---|---|"]
        for i, s in enumerate(seg["segments"]):
            lines.append(f"| {i + 1} | {s['t0']:.1f} | {s['t1']:.1f} | {_fmt(s['amplitude_deg'], 3)} | "
                         f"{_fmt(s['frequency_rad_s'], 3)} | {_fmt(s['tau'], 3)} | {_fmt(s['std'], 2)} |")
        lines += ["", seg["answer"]]
    lines += ["", "## Plots", ""] + [f"![{f}]({f})" for f in figs]
    return "\n".join(lines) + "\n"


def _plots(out: Path, ident: Identification, doc: dict[str, Any]) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names: list[str] = []
    # table of estimates
    fig, ax = plt.subplots(figsize=(8, 0.5 + 0.4 * len(doc["parameters"])))
    ax.axis("off")
    rows = [[n, _fmt(p["value"], 5) if p["identifiable"] else "not identifiable",
             _fmt(p["std"], 2), p["unit"]] for n, p in doc["parameters"].items()]
    ax.table(cellText=rows, colLabels=["parameter", "estimate", "1 sigma", "unit"], loc="center")
    fig.savefig(out / "estimates.png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    names.append("estimates.png")
    # criterion slices
    if ident.slices:
        fig, axes = plt.subplots(1, len(ident.slices), figsize=(5 * len(ident.slices), 3.6))
        axes = np.atleast_1d(axes)
        for ax, (n, pts) in zip(axes, ident.slices.items(), strict=False):
            x = np.array([p[0] for p in pts])
            j = np.array([p[1] for p in pts])
            ax.plot(x, j - j.min(), "o-")
            ax.axhline(0.5 * ident.fit.fisher.scale, color="k", lw=0.8, ls="--", label="1 sigma (dJ = s^2/2)")
            ax.set_xlabel(f"{n} ({PARAMETERS[n].unit})")
            ax.set_ylabel("J - min J")
            ax.set_title(f"criterion through {n}, others at the estimate")
            ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(out / "likelihood_profiles.png", dpi=110)
        plt.close(fig)
        names.append("likelihood_profiles.png")
    # residuals
    nis = ident.extra.get("nis", {})
    if nis:
        fig, axes = plt.subplots(len(nis), 1, figsize=(9, 2.2 * len(nis)), sharex=True)
        for ax, (k, (t, v)) in zip(np.atleast_1d(axes), nis.items(), strict=False):
            ok = np.isfinite(v)
            ax.plot(t[ok], np.sqrt(v[ok]), ".", ms=1.5)
            ax.set_ylabel(f"|nu|_S {k}")
        np.atleast_1d(axes)[-1].set_xlabel("t (s)")
        fig.suptitle("normalised innovations of the fit (sqrt NIS)")
        fig.tight_layout()
        fig.savefig(out / "residuals.png", dpi=110)
        plt.close(fig)
        names.append("residuals.png")
    p = ident.pitch
    if p:
        fig, ax = plt.subplots(figsize=(9, 3.6))
        deg = math.degrees(1.0)
        ax.plot(p["t"], p["measured"] * deg, "k", lw=1.2, label=f"measured ({doc['pitch_measured_from']})")
        ax.plot(p["t"], p["identified"] * deg, "C0", lw=1, label="re-simulated, identified")
        ax.plot(p["t"], p["nominal"] * deg, "C3", lw=0.8, ls="--", label="re-simulated, nominal")
        ax.set_xlabel("t (s)")
        ax.set_ylabel("pitch (deg)")
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(out / "pitch.png", dpi=110)
        plt.close(fig)
        names.append("pitch.png")
    return names


def to_json(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): to_json(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [to_json(v) for v in x]
    if isinstance(x, np.ndarray):
        return to_json(x.tolist())
    if isinstance(x, float | np.floating):
        return float(x) if math.isfinite(float(x)) else None
    if isinstance(x, np.integer):
        return int(x)
    return x


def dump(path: Path, doc: dict[str, Any]) -> None:
    path.write_text(json.dumps(to_json(doc), indent=2) + "\n")
