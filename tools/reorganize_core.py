"""One-time migration for issue 15: parachute_ros/core into domain subpackages.

Run from the repository root on a clean tree with nothing else in flight:

    python tools/reorganize_core.py && python tools/reorganize_core_fixups.py
    ruff check --fix parachute_ros tests benchmarks && make test

It git-moves every module of :data:`MOVES` (and the ``core/estimator`` package to
``core/estimation``), rewrites the package's relative imports as absolute ones, and rewrites
every import, dotted name (``parachute_ros.core.x``) and path (``core/x.py``) in the code,
tests, benchmarks and docs. It stops on a module under ``core/`` without a mapping (a module
added since: give it a domain in :data:`MOVES`). The fix-ups script then adapts what depends on
file locations (the numba cache groups, one per cache folder, and their test). Delete both
scripts once the move has landed.
"""
# ruff: noqa: E501
from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path.cwd()
PKG = "parachute_ros"

# old dotted module (relative to parachute_ros) -> new dotted module
MOVES: dict[str, str] = {
    # model
    "core.system": "core.model.system",
    "core.tables": "core.model.tables",
    "core.apparent_mass": "core.model.apparent_mass",
    "core.atmosphere": "core.model.atmosphere",
    "core.dynamics": "core.model.dynamics",
    "core.kernel": "core.model.kernel",
    "core.fastpath": "core.model.fastpath",
    "core.kinematics": "core.model.kinematics",
    "core.system_phases": "core.model.system_phases",
    "core.kernel3d": "core.model.kernel3d",
    "core.wind": "core.model.wind",
    # simulation
    "core.simulate": "core.simulation.simulate",
    "core.engines": "core.simulation.engines",
    "core.dop853": "core.simulation.dop853",
    "core.sweep": "core.simulation.sweep",
    "core.analysis": "core.simulation.analysis",
    "core.io": "core.simulation.io",
    "core.dop853_3d": "core.simulation.dop853_3d",
    "core.simulate3d": "core.simulation.simulate3d",
    # stability
    "core.linearize": "core.stability.linearize",
    "core.stability": "core.stability.margins",
    "core.stability_sweep": "core.stability.cubic",
    "core.coning": "core.stability.coning",
    # sensors
    "core.sensors": "core.sensors.models",
    "core.measurements": "core.sensors.samples",
    "core.calibration": "core.sensors.calibration",
    "core.calibration_file": "core.sensors.calibration_file",
    "core.still": "core.sensors.still",
    # intake (ROS-free node input logic)
    "ros.arrival": "core.intake.arrival",
    "ros.ordering": "core.intake.ordering",
    "ros.batching": "core.intake.batching",
    # evaluation
    "core.estimator.offline": "core.evaluation.offline",
    "core.phases": "core.evaluation.phases",
    "core.estimator.draws": "core.evaluation.draws",
    "core.estimator.baseline": "core.evaluation.baseline",
    "core.estimator.baseline_series": "core.evaluation.baseline_series",
}
# whole packages renamed (their remaining modules follow)
PACKAGE_MOVES = {"core.estimator": "core.estimation", "core.estimator3d": "core.estimation3d"}
STAY = {"core", "core.errors", "core.jit", "core.jit_cache", "core.paths", "core.validate"}

PURPOSE = {
    "model": "The canopy-store model: system, coefficient tables, apparent mass, atmosphere, equations, kernel.",
    "simulation": "Time-domain simulation of the descent, parametric studies and their post-processing.",
    "stability": "Trim, linearisation and the pitching-mode cubic: roots, Routh-Hurwitz margins, critical slope.",
    "sensors": "Sensor samples as the core sees them and the sensor error models (profiles).",
    "intake": "ROS-free input logic of the live node: arrival ordering, late barometer samples, batching.",
    "evaluation": "Offline runs, consistency against truth, make-bag draws and the model-free baseline.",
}


def new_name(old: str) -> str:
    """Map an old dotted module name (relative to the package) to its new name."""
    if old in MOVES:
        return MOVES[old]
    for a, b in PACKAGE_MOVES.items():
        if old == a or old.startswith(a + "."):
            return b + old[len(a):]
    return old


def module_of(path: Path) -> str:
    rel = path.relative_to(ROOT / PKG).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def known_modules() -> set[str]:
    out = set()
    for p in (ROOT / PKG).rglob("*.py"):
        out.add(module_of(p))
    return out


def check_mapping(mods: set[str]) -> None:
    bad = []
    for m in sorted(mods):
        if not m.startswith("core"):
            continue
        if m in STAY or m in MOVES or m.split(".")[:2] == ["core", "identification"] or any(m == a or m.startswith(a + ".") for a in PACKAGE_MOVES):
            continue
        bad.append(m)
    if bad:
        sys.exit(f"unmapped core modules: {bad}")


IMPORT_RE = re.compile(r"^(?P<ind>\s*)from (?P<dots>\.*)(?P<mod>[\w.]*) import (?P<names>.*)$")


def resolve_from(file_mod: str, is_pkg: bool, dots: str, mod: str) -> str | None:
    """Absolute dotted target (relative to the package, '' = package root) of a from-import."""
    if not dots:
        if mod == PKG:
            return ""
        if mod.startswith(PKG + "."):
            return mod[len(PKG) + 1:]
        return None
    base = file_mod.split(".") if file_mod else []
    if not is_pkg:
        base = base[:-1]
    up = len(dots) - 1
    if up:
        base = base[:-up] if up <= len(base) else None
        if base is None:
            return None
    return ".".join([*base, *([mod] if mod else [])])


def rewrite_imports(text: str, mods: set[str]) -> str:
    out_lines = []
    for line in text.splitlines(keepends=True):
        m = IMPORT_RE.match(line.rstrip("\n"))
        if not m:
            out_lines.append(line)
            continue
        # only absolute forms here (relative imports were made absolute per file before)
        target = resolve_from("", True, m["dots"], m["mod"]) if not m["dots"] else None
        if target is None:
            out_lines.append(line)
            continue
        names = m["names"]
        ind = m["ind"]
        # "from X import a, b" where a, b are modules of package X
        simple = [n.strip() for n in names.split(",")] if "(" not in names and "#" not in names else None
        if simple and all((f"{target}.{n.split(' as ')[0].strip()}" if target else n.split(" as ")[0].strip()) in mods
                          for n in simple):
            groups: dict[str, list[str]] = {}
            for n in simple:
                base = n.split(" as ")[0].strip()
                full = f"{target}.{base}" if target else base
                nm = new_name(full)
                parent, _, leaf = nm.rpartition(".")
                alias = n.split(" as ")[1].strip() if " as " in n else None
                entry = leaf if (alias is None and leaf == base) else f"{leaf} as {alias or base}"
                groups.setdefault(parent, []).append(entry)
            nl = "\n" if line.endswith("\n") else ""
            for parent, entries in groups.items():
                pk = f"{PKG}.{parent}" if parent else PKG
                out_lines.append(f"{ind}from {pk} import {', '.join(entries)}{nl}")
            continue
        nm = new_name(target)
        pk = f"{PKG}.{nm}" if nm else PKG
        nl = "\n" if line.endswith("\n") else ""
        out_lines.append(f"{ind}from {pk} import {names}{nl}")
    return "".join(out_lines)


def absolutize(text: str, file_mod: str, is_pkg: bool) -> str:
    out = []
    for line in text.splitlines(keepends=True):
        m = IMPORT_RE.match(line.rstrip("\n"))
        if m and m["dots"]:
            target = resolve_from(file_mod, is_pkg, m["dots"], m["mod"])
            if target is None:
                sys.exit(f"cannot resolve {line!r} in {file_mod}")
            nl = "\n" if line.endswith("\n") else ""
            pk = f"{PKG}.{target}" if target else PKG
            line = f"{m['ind']}from {pk} import {m['names']}{nl}"
        out.append(line)
    return "".join(out)


def dotted_rewrite(text: str) -> str:
    """parachute_ros.core.x.y references in any text (strings, docs, -m invocations)."""
    olds = sorted({*MOVES, *PACKAGE_MOVES}, key=len, reverse=True)
    pat = re.compile(r"parachute_ros\.(" + "|".join(re.escape(o) for o in olds) + r")(?P<rest>(\.\w+)*)(?![\w])")

    def sub(m: re.Match[str]) -> str:
        full = m.group(1) + (m["rest"] or "")
        # longest mapped prefix
        parts = full.split(".")
        for k in range(len(parts), 0, -1):
            head = ".".join(parts[:k])
            if head in MOVES or any(head == a for a in PACKAGE_MOVES):
                return "parachute_ros." + new_name(head) + ("." + ".".join(parts[k:]) if parts[k:] else "")
        return m.group(0)

    return pat.sub(sub, text)


def path_rewrite(text: str) -> str:
    """core/x.py style path references in docs and docstrings."""
    pairs = []
    for old, new in MOVES.items():
        pairs.append((old.replace(".", "/") + ".py", new.replace(".", "/") + ".py"))
    pairs.sort(key=lambda p: len(p[0]), reverse=True)
    for old, new in pairs:
        text = re.sub(r"(?<![\w/])(parachute_ros/)?" + re.escape(old), lambda m, n=new: (m.group(1) or "") + n, text)
    text = re.sub(r"(?<![\w/])(parachute_ros/)?core/estimator/", lambda m: (m.group(1) or "") + "core/estimation/", text)
    text = re.sub(r"(?<![\w/])(parachute_ros/)?core/estimator(?![\w/])", lambda m: (m.group(1) or "") + "core/estimation", text)
    return text


def main() -> None:
    dry = "--dry-run" in sys.argv
    mods = known_modules()
    check_mapping(mods)
    py_files = [p for p in ROOT.rglob("*.py") if ".venv" not in p.parts and ".git" not in p.parts
                and "build" not in p.parts and "install" not in p.parts]
    # 1. make the package's relative imports absolute (with the OLD names)
    for p in py_files:
        if (ROOT / PKG) in p.parents:
            t = p.read_text()
            t2 = absolutize(t, module_of(p), p.name == "__init__.py")
            if t2 != t and not dry:
                p.write_text(t2)
    # 2. rewrite imports and dotted names everywhere, paths in docs
    text_files = [*py_files, *[p for p in ROOT.rglob("*") if p.suffix in {".md", ".yaml", ".yml", ".toml", ".cfg", ".xml", ".txt"}
                               and ".venv" not in p.parts and ".git" not in p.parts], ROOT / "Makefile"]
    for p in text_files:
        if not p.is_file():
            continue
        t = p.read_text()
        t2 = t
        if p.suffix == ".py":
            t2 = rewrite_imports(t2, mods)
        t2 = "".join(ln if (p.suffix == ".py" and IMPORT_RE.match(ln.rstrip("\n"))) else path_rewrite(dotted_rewrite(ln))
                     for ln in t2.splitlines(keepends=True))
        if t2 != t and not dry:
            p.write_text(t2)
    # 3. git mv
    if dry:
        return
    for pkg in {new_name(o).rsplit(".", 1)[0] for o in [*MOVES]} - set(PACKAGE_MOVES.values()):
        d = ROOT / PKG / pkg.replace(".", "/")
        d.mkdir(parents=True, exist_ok=True)
    for a, b in PACKAGE_MOVES.items():
        assert not (ROOT / PKG / b.replace(".", "/")).exists(), b
        subprocess.run(["git", "mv", f"{PKG}/{a.replace('.', '/')}", f"{PKG}/{b.replace('.', '/')}"], check=True)
    for old, new in MOVES.items():
        src = ROOT / PKG / (old.replace(".", "/") + ".py")
        for a, b in PACKAGE_MOVES.items():  # moved with its package already
            if old.startswith(a + "."):
                src = ROOT / PKG / (b + old[len(a):]).replace(".", "/")
                src = src.with_suffix(".py")
        dst = ROOT / PKG / (new.replace(".", "/") + ".py")
        subprocess.run(["git", "mv", str(src), str(dst)], check=True)
    for pkg, purpose in PURPOSE.items():
        init = ROOT / PKG / "core" / pkg / "__init__.py"
        if not init.exists():
            init.write_text(f'"""{purpose}"""\n')
            subprocess.run(["git", "add", str(init)], check=True)


if __name__ == "__main__":
    main()
