"""The coning check per preset: linearised 3-D whirl modes against the nonlinear simulation.

    .venv/bin/python benchmarks/coning_table.py                 # spins 0, 90, 360 deg/s
    .venv/bin/python benchmarks/coning_table.py --spin 0 --spin 720
    .venv/bin/python benchmarks/coning_table.py --smoke          # one preset, spin 90 (CI smoke path)

For every system preset (the runs of tests/test_model3d.py: duration and initial tilt per preset,
half of the tilt out of the plane) prints, per whirl mode, the predicted damping rate -Re(s) and
frequency Im(s) (core/stability/coning.py, density at the run's mean altitude), the ones fitted to the
simulated axis tilt and the % errors. A negative damping rate is a growing mode.
"""

from __future__ import annotations

import argparse
import sys

CASES = {  # preset: (duration s, initial tilt deg), as in tests/test_model3d.py
    "cruciform_2to1": (40.0, 2.0), "cruciform_4to1": (12.0, 2.0), "ringslot": (20.0, 2.0),
    "prometheus_drogue": (5.0, 2.0), "prometheus_main": (8.0, 2.0),
    "hemispherical": (8.0, 0.1), "flat_circular": (8.0, 0.1), "default": (8.0, 0.1),
}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spin", type=float, action="append", help="spin rate, deg/s (repeatable; default 0 90 360)")
    ap.add_argument("--system", action="append", help="preset(s) (default: all)")
    ap.add_argument("--override", action="append", default=[], help="system override key=value (repeatable)")
    ap.add_argument("--duration", type=float, help="s, instead of the preset's run length")
    ap.add_argument("--smoke", action="store_true", help="cruciform_4to1 at spin 90 deg/s only")
    args = ap.parse_args()
    if args.smoke:
        args.system, args.spin = ["cruciform_4to1"], [90.0]

    from parachute_ros.core.model.system import load_system
    from parachute_ros.core.stability.coning import simulated_coning

    spins = args.spin or [0.0, 90.0, 360.0]
    print("| preset | spin deg/s | mode | predicted rate 1/s | simulated rate 1/s | error % | predicted "
          "frequency rad/s | simulated frequency rad/s | error % |")
    print("|---|---|---|---|---|---|---|---|---|")
    worst = 0.0
    for name in args.system or sorted(CASES):
        system = load_system(name, overrides=args.override)
        duration, tilt = CASES.get(name, (12.0, 2.0))
        duration = args.duration or duration
        for spin in spins:
            pred, fit = simulated_coning(system, spin_dps=spin, duration_s=duration, tilt_deg=tilt)
            for lam, got in sorted(zip(pred, fit, strict=True), key=lambda pr: pr[0].imag):
                er = 100.0 * abs(got.real - lam.real) / abs(lam.real)
                ef = 100.0 * abs(got.imag - lam.imag) / abs(lam.imag)
                worst = max(worst, er, ef)
                mode = "ccw-down (+Im)" if lam.imag > 0 else "cw-down (-Im)"
                print(f"| {name} | {spin:g} | {mode} | {-lam.real:.4f} | {-got.real:.4f} | {er:.2f} | "
                      f"{lam.imag:+.4f} | {got.imag:+.4f} | {ef:.3f} |")
    print(f"largest error: {worst:.2f} %")
    return 0


if __name__ == "__main__":
    sys.exit(main())
