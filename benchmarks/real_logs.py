"""The real logs of ``bags/`` with defaults: per steady phase, the figures of issue 18's acceptance.

    .venv/bin/python benchmarks/real_logs.py                      # defaults (imu_baro where an IMU is)
    .venv/bin/python benchmarks/real_logs.py --mode baro_only     # barometer only
    .venv/bin/python benchmarks/real_logs.py --adaptive-noise off
    .venv/bin/python benchmarks/real_logs.py --smoke              # one log (CI smoke path)
    .venv/bin/python benchmarks/real_logs.py --param model.vertical_wind=false   # any estimator parameter
    .venv/bin/python benchmarks/real_logs.py --filter spatial     # the 3-D filter on the FIRM logs
    .venv/bin/python benchmarks/real_logs.py --filter spatial --smoke   # one FIRM log
    .venv/bin/python benchmarks/real_logs.py --filter spatial --port-error phase   # Gauss-Markov port error
    .venv/bin/python benchmarks/real_logs.py --filter spatial --lever-arm phase    # IMU lever arm per phase

Runs ``parachute-ros estimate`` (in process, no plots, no MCAP) on the Prometheus TeleMetrum log
and the four NCSU FIRM logs with their phases files, then prints per phase: resets, NIS in band
per fused sensor, the descent-rate median, its median error against the 3 s barometric
derivative, the fraction of 10 s means of (estimate - reference) within +-2 sigma, the median
sigma, the logger's own speed (Prometheus); and the two boards of the subscale FIRM flight
(airbrakes bay, nose cone) against each other.

``--filter spatial`` runs ``parachute-ros estimate3d`` (the 3-D quaternion UKF, phase by phase
with the log calibration) on the four FIRM logs instead and prints per phase: resets, NIS in band
(imu 6 dof, baro), the descent-rate median and its median error against the 3 s barometric
derivative, the 10 s means within +-2 sigma, the median tilt of the filter and of the Fusion AHRS
on the same samples and their median difference, the port error found in the phase's pressure
(stationary std, time constant); and the two subscale boards against each other.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path
from typing import Any

from parachute_ros.cli.main import main

BAGS = Path(__file__).resolve().parents[1] / "bags"
LOGS = [("prometheus_telemetrum", BAGS / "prometheus_telemetrum", "prometheus"),
        ("government_work_1_airbrakes", BAGS / "ncsu_firm" / "government_work_1_airbrakes", "firm_subscale"),
        ("government_work_1_nosecone", BAGS / "ncsu_firm" / "government_work_1_nosecone", "firm_subscale"),
        ("jackpot_launch_3", BAGS / "ncsu_firm" / "jackpot_launch_3", "firm_jackpot3"),
        ("jackpot_launch_4", BAGS / "ncsu_firm" / "jackpot_launch_4", "firm_jackpot4")]


SPATIAL_LOGS = LOGS[1:]


def _fmt(v: Any, spec: str) -> str:
    return "-" if v is None else format(v, spec)


def run(extra: list[str], logs: list[tuple[str, Path, str]], *, spatial: bool = False) -> dict[str, dict[str, Any]]:
    out: dict[str, dict[str, Any]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, bag, system in logs:
            dest = Path(tmp) / name
            cmd = (["estimate3d", str(bag), "--system", system, "--out", str(dest)] if spatial else
                   ["estimate", str(bag), "--system", system, "--out", str(dest), "--no-mcap", "--no-plots"])
            code = main([*cmd, *extra])
            if code != 0:
                raise SystemExit(f"estimate {bag} failed with {code}")
            out[name] = json.loads((dest / "summary.json").read_text())
    return out


def table(summaries: dict[str, dict[str, Any]]) -> str:
    lines = ["| log | phase | mode | steady window s | resets | NIS in band | descent rate median m/s | "
             "median error vs 3 s baro derivative m/s (median abs) | 10 s means within 2σ (blocks) | "
             "median σ m/s | vs logger m/s | wind_up median (σ) m/s |", "|" + "---|" * 12]
    for name, s in summaries.items():
        for ph, p in s.get("phases", {}).items():
            nis = ", ".join(f"{k} {_fmt(v, '.2f')}" for k, v in p["nis_in_band_fraction"].items())
            lines.append(
                f"| {name} | {ph} | {s['mode']} | {p['steady_s'][0]:.1f}–{p['steady_s'][1]:.1f} | {p['resets']} | "
                f"{nis} | {p['descent_rate_median_mps']:.2f} | {p['median_error_mps']:+.2f} "
                f"({p['median_abs_error_mps']:.2f}) | {_fmt(p['ten_s_means_within_2sigma_fraction'], '.2f')} "
                f"({p['ten_s_blocks']}) | {p['descent_rate_std_median_mps']:.2f} | "
                f"{_fmt(p.get('logger_median_diff_mps'), '+.2f')} | {_fmt(p.get('wind_up_median_mps'), '+.2f')} "
                f"({_fmt(p.get('wind_up_std_median_mps'), '.2f')}) |")
    lines += ["\n" + line for line in _boards(summaries)]
    return "\n".join(lines)


def _boards(summaries: dict[str, dict[str, Any]]) -> list[str]:
    a, b = summaries.get("government_work_1_airbrakes"), summaries.get("government_work_1_nosecone")
    lines = []
    if a and b:
        for ph in ("drogue", "main"):
            if ph in a.get("phases", {}) and ph in b.get("phases", {}):
                va, vb = a["phases"][ph]["descent_rate_median_mps"], b["phases"][ph]["descent_rate_median_mps"]
                lines.append(f"subscale {ph}: airbrakes board {va:.2f} m/s, nose-cone board {vb:.2f} m/s, "
                             f"difference {va - vb:+.2f} m/s")
    return lines


def _port(port: dict[str, float] | None) -> str:
    return "-" if port is None else f"{port['std_pa']:.0f} / {port['tau_s']:.2f}"


def spatial_table(summaries: dict[str, dict[str, Any]]) -> str:
    lines = ["| log | phase | steady window s | resets | NIS in band imu / baro | descent rate median m/s | "
             "median error vs 3 s baro derivative m/s (median abs) | 10 s means within 2σ (blocks) | median σ m/s | "
             "tilt median UKF / AHRS ° | tilt median diff ° (median abs) | port error σ Pa / τ s |",
             "|" + "---|" * 12]
    for name, s in summaries.items():
        for ph, p in s.get("phases", {}).items():
            nis = p["nis_in_band_fraction"]
            lines.append(
                f"| {name} | {ph} | {p['steady_s'][0]:.1f}–{p['steady_s'][1]:.1f} | {p['resets']} | "
                f"{_fmt(nis['imu'], '.2f')} / {_fmt(nis['baro'], '.2f')} | "
                f"{_fmt(p['descent_rate_median_mps'], '.2f')} | "
                f"{_fmt(p['median_error_mps'], '+.2f')} ({_fmt(p['median_abs_error_mps'], '.2f')}) | "
                f"{_fmt(p['ten_s_means_within_2sigma_fraction'], '.2f')} ({p['ten_s_blocks']}) | "
                f"{_fmt(p['descent_rate_std_median_mps'], '.2f')} | {_fmt(p['tilt_median_deg'], '.1f')} / "
                f"{_fmt(p['baseline_tilt_median_deg'], '.1f')} | {_fmt(p['tilt_median_difference_deg'], '+.1f')} "
                f"({_fmt(p['tilt_median_abs_difference_deg'], '.1f')}) | {_port(p.get('port_error_from_data'))} |")
    return "\n".join([*lines, "", *_boards(summaries)])


def main_() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--mode", choices=("auto", "imu_baro", "baro_only"), default="auto")
    parser.add_argument("--adaptive-noise", choices=("off", "phase"), default="phase")
    parser.add_argument("--lever-arm", choices=("off", "phase"), default="off",
                        help="spatial: the IMU's lever arm fitted per phase, or off (default)")
    parser.add_argument("--port-error", choices=("off", "phase"), default="off",
                        help="spatial: the barometer's Gauss-Markov port error per phase, or off (default)")
    parser.add_argument("--filter", choices=("planar", "spatial"), default="planar",
                        help="planar: parachute-ros estimate (default); spatial: estimate3d on the FIRM logs")
    parser.add_argument("--param", action="append", default=[], metavar="name=value",
                        help="planar: an estimator parameter for every log (repeatable): model.vertical_wind=false")
    parser.add_argument("--smoke", action="store_true",
                        help="one log: Prometheus (planar), the subscale airbrakes board (spatial)")
    args = parser.parse_args()
    if args.filter == "spatial":
        extra = ["--adaptive-noise", args.adaptive_noise, "--port-error", args.port_error,
                 "--lever-arm", args.lever_arm]
        print(spatial_table(run(extra, SPATIAL_LOGS[:1] if args.smoke else SPATIAL_LOGS, spatial=True)))
        return
    extra = ["--mode", args.mode, "--adaptive-noise", args.adaptive_noise,
             *(a for p in args.param for a in ("--param", p))]
    print(table(run(extra, LOGS[:1] if args.smoke else LOGS)))


if __name__ == "__main__":
    main_()
