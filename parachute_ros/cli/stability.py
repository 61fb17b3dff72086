"""``parachute-ros stability``: trim, the paper's cubic, its roots, Routh-Hurwitz margins.

``--json`` prints :meth:`parachute_ros.core.stability.margins.StabilityResult.to_json_dict` (the same
object the ROS node publishes), without NaN (undefined values are ``null``). A phases file
(``config/systems/prometheus.yaml``: one system per flight phase) gives one table per phase, or
with ``--json`` one object per phase name.
"""

from __future__ import annotations

import argparse
import json
import math

from parachute_ros.cli.common import add_system_arguments
from parachute_ros.core.model.system_phases import load_phase_systems
from parachute_ros.core.stability.margins import StabilityResult, analyze


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_system_arguments(parser)
    parser.add_argument("--altitude", type=float, default=0.0,
                        help="altitude of the analysis, m MSL (density frozen there; default 0)")
    parser.add_argument("--time-lag", type=float, default=None, metavar="S",
                        help="time lag tau of the canopy force, s (default: the system's time_lag.tau_s)")
    parser.add_argument("--pade-order", type=int, default=3,
                        help="order of the Pade approximant of the lag (default 3; used when tau > 0)")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of a table")


def _num(v: object, unit: str = "") -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.6g}{unit}"
    return str(v)


def _root(z: list[float]) -> str:
    re, im = z
    return f"{re:+.5f}" + (f" {im:+.5f}j" if im != 0.0 else "")


def table(result: StabilityResult) -> str:
    """A readable multi-section report of the analysis."""
    j = result.to_json_dict()
    eq, d, rh = j["equilibrium"], j["derived"], j["routh_hurwitz"]
    lines = [f"stability of {j['system']!r} at {j['altitude_m']:g} m MSL"
             + (f", time lag {j['time_lag_s']:g} s (Pade order {j['pade_order']})" if j["pade_order"] else ""),
             "",
             "equilibrium",
             f"  V0              {eq['V0']:.5g} m/s",
             f"  alpha_trim      {math.degrees(eq['alpha_trim_rad']):.4f} deg",
             f"  theta_trim      {math.degrees(eq['theta_trim_rad']):.4f} deg",
             "derived (SI, z from the model origin towards the store)"]
    lines += [f"  {k:<15} {_num(d[k])}" for k in ("m", "Iyy", "z_s", "z_c", "z_a", "a11", "a33", "a55",
                                                "rho", "A", "CT0", "CN_alpha", "g")]
    lines += ["cubic A3 s^3 + A2 s^2 + A1 s + A0",
              "  " + "  ".join(f"{n}={v:.6g}" for n, v in zip(("A3", "A2", "A1", "A0"), j["cubic"], strict=True)),
              f"pitch-plane roots ({j['eigenvalue_source']}), 1/s"]
    lines += [f"  {_root(z)}" for z in j["eigenvalues"]]
    lines += [f"  heave           {_num(j['heave_eigenvalue'], ' 1/s')}",
              "oscillatory mode",
              f"  damping rate    {_num(j['damping_rate'], ' 1/s')}",
              f"  damping ratio   {_num(j['damping_ratio'])}",
              f"  frequency       {_num(j['frequency_rad_s'], ' rad/s')}",
              f"  period          {_num(j['period_s'], ' s')}",
              f"stable            {_num(j['stable'])}",
              f"Routh-Hurwitz     {_num(rh['stable'])}  ({rh['polynomial']})"]
    lines += [f"  {k:<15} {_num(v)}" for k, v in rh["margins"].items()]
    lines += [f"critical CN_alpha {_num(j['critical_CN_alpha'], ' /rad')}"
              + (f" (stable up to {j['critical_CN_alpha_upper']:.5g} /rad)" if j["critical_CN_alpha_upper"] else ""),
              f"linearization    {'agrees' if j['linearization_agrees'] else 'DISAGREES'} with the "
              f"cubic (max relative deviation {j['linearization']['max_deviation']:.2e})"]
    lines += [f"note: {n}" for n in j["notes"]]
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    first, phases = load_phase_systems(args.system, overrides=list(args.overrides))
    results = {name: analyze(system, altitude_m=args.altitude, pade_order=args.pade_order, tau_s=args.time_lag)
               for name, system in (phases or {"": first}).items()}
    if args.json:
        out = {k: r.to_json_dict() for k, r in results.items()} if phases else results[""].to_json_dict()
        print(json.dumps(out, indent=2, allow_nan=False))
        return 0
    for k, (name, result) in enumerate(results.items()):
        if name:
            print(("\n" if k else "") + f"phase {name}: system {phases[name].name}")
        print(table(result))
    return 0
