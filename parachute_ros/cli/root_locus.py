"""``parachute-ros root-locus``: root loci of the pitch cubic over CN_alpha (the paper's Figs. 4, 5).

For each value of ``--vary dotted.key=start:stop:count`` (e.g. ``apparent_mass.k33=1.6:2.6:6``,
the paper's Fig. 4, or ``apparent_mass.k11`` for Fig. 5) the system is rebuilt with that override,
trimmed, and the roots of the cubic are traced over ``--cn-alpha start:stop:count`` (1/rad, the
slope as a free parameter). The plot shows the loci in the complex plane with the stability
boundary (imaginary axis) and the critical points (roots at the critical CN_alpha), and the damping
rate of the oscillatory pair against CN_alpha.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from parachute_ros.cli.common import add_system_arguments, output_path
from parachute_ros.core.errors import ConfigError
from parachute_ros.core.model.system import Derived, load_system
from parachute_ros.core.stability.cubic import CubicInputs, critical_cn_alpha, sweep_cn_alpha
from parachute_ros.core.stability.linearize import find_trim

TICKS = (0.5, 1.0, 2.0)  # 1/rad, CN_alpha values marked along each locus


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_system_arguments(parser)
    parser.add_argument("--vary", required=True, metavar="dotted.key=start:stop:count",
                        help="parameter to vary, e.g. apparent_mass.k33=1.6:2.6:6")
    parser.add_argument("--cn-alpha", default="0.02:3:300", metavar="start:stop:count",
                        help="range of dCN/dalpha, 1/rad (default 0.02:3:300)")
    parser.add_argument("--altitude", type=float, default=0.0, help="altitude, m MSL (default 0)")
    parser.add_argument("--plot", required=True, help="PNG file to write")
    parser.add_argument("--force", action="store_true", help="overwrite an existing plot")


def parse_range(text: str, what: str) -> NDArray[np.float64]:
    """``start:stop:count`` -> linspace; errors name the option and the value."""
    parts = text.split(":")
    try:
        if len(parts) != 3:
            raise ValueError
        start, stop, count = float(parts[0]), float(parts[1]), int(parts[2])
    except ValueError as err:
        raise ConfigError(f"{what}: expected start:stop:count (count an integer), got {text!r}") from err
    if count < 1 or not (math.isfinite(start) and math.isfinite(stop)):
        raise ConfigError(f"{what}: expected finite start, stop and count >= 1, got {text!r}")
    return np.linspace(start, stop, count)


@dataclass(frozen=True)
class Locus:
    value: float  # of the varied parameter
    derived: Derived
    cn_alpha: NDArray[np.float64]
    roots: NDArray[np.complex128]  # (len(cn_alpha), 3)
    critical: float | None
    critical_roots: NDArray[np.complex128] | None


def loci(args: argparse.Namespace) -> tuple[str, list[Locus]]:
    if "=" not in args.vary:
        raise ConfigError(f"--vary: expected dotted.key=start:stop:count, got {args.vary!r}")
    key, spec = args.vary.split("=", 1)
    values = parse_range(spec, f"--vary {key}")
    cn = parse_range(args.cn_alpha, "--cn-alpha")
    out = []
    for v in values:
        system = load_system(args.system, overrides=[*args.overrides, f"{key}={float(v)!r}"])
        trim = find_trim(system, altitude_m=args.altitude)
        d = system.derived(altitude_m=args.altitude, alpha_rad=trim.alpha_rad)
        p = CubicInputs.from_derived(d)
        crit, _ = critical_cn_alpha(d)
        croots = sweep_cn_alpha(p, np.array([crit]))[0] if crit is not None else None
        out.append(Locus(float(v), d, cn, sweep_cn_alpha(p, cn), crit, croots))
    return key, out


def plot(key: str, data: list[Locus], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(13, 5.8), gridspec_kw={"width_ratios": [1.25, 1]})
    cmap = plt.get_cmap("viridis")
    for i, loc in enumerate(data):
        color = cmap(i / max(len(data) - 1, 1))
        r = loc.roots
        osc = np.where(r.imag > 1e-9, r, np.nan)
        upper = np.array([row[~np.isnan(row)][0] if np.any(~np.isnan(row)) else np.nan for row in osc])
        crit_txt = "none" if loc.critical is None else f"{loc.critical:.3f}"
        label = f"{key.split('.')[-1]} = {loc.value:.4g}  (critical CNα {crit_txt})"
        ax.plot(upper.real, upper.imag, color=color, lw=1.8, label=label)
        real = np.where(np.abs(r.imag) <= 1e-9, r.real, np.nan)
        for k in range(3):
            ax.plot(real[:, k], np.zeros(len(loc.cn_alpha)), ".", color=color, ms=2)
        ax.plot(upper.real[0], upper.imag[0], "o", mfc="white", color=color, ms=5)
        ax2.plot(loc.cn_alpha, -upper.real, color=color, lw=1.8, label=label)
        if loc.critical is not None and loc.critical_roots is not None:
            zc = loc.critical_roots[np.argmax(loc.critical_roots.imag)]
            ax.plot(zc.real, zc.imag, "kx", ms=9, mew=2)
            ax2.plot(loc.critical, 0.0, "kx", ms=9, mew=2)
        for tick in TICKS:
            if loc.cn_alpha[0] <= tick <= loc.cn_alpha[-1]:
                zt = sweep_cn_alpha(CubicInputs.from_derived(loc.derived), np.array([tick]))[0]
                zt = zt[np.argmax(zt.imag)]
                ax.plot(zt.real, zt.imag, ".", color="k", ms=4)
                if i == len(data) - 1:
                    ax.annotate(f"CNα={tick:g}", (zt.real, zt.imag), textcoords="offset points",
                                xytext=(0, 6), ha="center", fontsize=7)
        own = loc.derived.CN_alpha
        if loc.cn_alpha[0] <= own <= loc.cn_alpha[-1]:
            zo = sweep_cn_alpha(CubicInputs.from_derived(loc.derived), np.array([own]))[0]
            zo = zo[np.argmax(zo.imag)]
            ax.plot(zo.real, zo.imag, "s", color=color, ms=6, mec="k")
    xlim = ax.get_xlim()
    ax.axvspan(0.0, max(xlim[1], 0.05), color="tab:red", alpha=0.08, lw=0)
    ax.axvline(0.0, color="tab:red", lw=1.5)
    ax.text(0.0, ax.get_ylim()[1], " unstable ", color="tab:red", ha="left", va="top", fontsize=9)
    ax.set_xlim(xlim[0], max(xlim[1], 0.05))
    ax.set_xlabel("Re λ  [1/s]  (growth rate)")
    ax.set_ylabel("Im λ  [rad/s]  (frequency)")
    ax.set_title("root loci over CNα (o: lowest CNα, •: CNα = 0.5, 1, 2, ■: the system's CNα, "
                 "×: critical)", fontsize=9)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="lower left")
    ax2.axhline(0.0, color="tab:red", lw=1.5)
    ax2.axhspan(min(ax2.get_ylim()[0], -0.05), 0.0, color="tab:red", alpha=0.08, lw=0)
    ax2.set_xlabel("CNα = dCN/dα  [1/rad]")
    ax2.set_ylabel("damping rate −Re λ of the oscillatory pair  [1/s]")
    ax2.set_title("damping rate (below 0: dynamically unstable)", fontsize=9)
    ax2.grid(True, alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def run(args: argparse.Namespace) -> int:
    png = output_path(args.plot, force=args.force, what="plot")
    key, data = loci(args)
    name = load_system(args.system, overrides=list(args.overrides)).name
    print(f"{'value':>10}  {'critical CN_alpha':>18}  {'V0':>8}  roots at the system's CN_alpha")
    for loc in data:
        roots = sweep_cn_alpha(CubicInputs.from_derived(loc.derived), np.array([loc.derived.CN_alpha]))[0]
        crit = "-" if loc.critical is None else f"{loc.critical:.5f}"
        txt = ", ".join(f"{z.real:+.4f}{z.imag:+.4f}j" for z in roots)
        print(f"{loc.value:>10.4g}  {crit:>18}  {loc.derived.V0:>8.4f}  {txt}")
    plot(key, data, png, f"{name}: effect of {key} at {args.altitude:g} m")
    print(f"wrote {png}")
    return 0
