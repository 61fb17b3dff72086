"""Parametric studies of the descent (the kind of the paper's Figs. 6-12).

A study varies one parameter over a list of values with every other parameter at its base value;
each value is one simulation, summarised by :func:`.analysis.summarize` (steady descent speed,
oscillation period, logarithmic decrement, damping ratio). A study key is either a dotted system
key (``store.mass_kg``, ``lines.length_m``, ``canopy.diameter_m``, ``time_lag.tau_s``,
``apparent_mass.model``, ...; applied like ``--set``) or a pseudo-key of the run itself
(:data:`PSEUDO_KEYS`: ``altitude`` in m MSL, ``initial_pitch_deg`` in deg). Runs of an
``altitude`` study are not stopped at the ground, so a start at sea level runs as long as the
others (the standard atmosphere is tabulated down to -1000 m).

Every case is validated before anything runs, and a bad value raises :class:`ConfigError`
naming the key and the value. A run whose integration fails is reported as such (``status``),
never silently dropped; a run that reaches the ground, or whose angle of attack leaves the
aerodynamic tables (the system tumbled), says so in ``status`` too.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray

from parachute_ros.core.errors import ConfigError, SolverError
from parachute_ros.core.model.system import System, load_system
from parachute_ros.core.simulation.analysis import Summary, summarize
from parachute_ros.core.simulation.simulate import SimulationOptions, simulate

Array = NDArray[np.float64]

#: keys that set the run instead of the system: name -> (SimulationOptions field, unit)
PSEUDO_KEYS: dict[str, tuple[str, str]] = {
    "altitude": ("altitude_m", "m MSL"),
    "initial_pitch_deg": ("initial_pitch_deg", "deg"),
}
#: companions of apparent_mass.model: switching to a table drops the constant-model fields
_TABLE_DROPS = ("apparent_mass.preset", "apparent_mass.k11", "apparent_mass.k33")


def parse_value(text: str) -> Any:
    """A command-line value: int, float, else YAML (strings, booleans)."""
    s = text.strip()
    for conv in (int, float):
        try:
            return conv(s)
        except ValueError:
            pass
    try:
        return yaml.safe_load(s)
    except yaml.YAMLError as err:
        raise ConfigError(f"value {text!r} is not valid YAML: {err}") from err


@dataclass(frozen=True)
class Study:
    key: str
    texts: tuple[str, ...]  # values as typed, used as labels

    @property
    def values(self) -> tuple[Any, ...]:
        return tuple(parse_value(t) for t in self.texts)


def parse_vary(text: str) -> Study:
    """``dotted.key=v1,v2,...`` -> :class:`Study`."""
    if "=" not in text:
        raise ConfigError(f"--vary {text!r}: expected dotted.key=v1,v2,..., e.g. store.mass_kg=40,60,80")
    key, values = (part.strip() for part in text.split("=", 1))
    texts = tuple(v.strip() for v in values.split(","))
    if not key or not all(texts):
        raise ConfigError(f"--vary {text!r}: a key and a comma-separated list of values are required")
    return Study(key, texts)


@dataclass(frozen=True)
class Case:
    """One run of a study: the system source with overrides, and the run options."""

    study: str
    label: str  # the value as typed
    value: Any
    source: str | dict[str, Any]
    overrides: dict[str, Any]
    options: SimulationOptions

    def system(self) -> System:
        return load_system(self.source, overrides=self.overrides)


def _case(study: Study, text: str, source: str | dict[str, Any], base: dict[str, Any],
          options: SimulationOptions) -> Case:
    value = parse_value(text)
    where = f"--vary {study.key}={text}"
    overrides = dict(base)
    opts = options
    if study.key in PSEUDO_KEYS:
        name, unit = PSEUDO_KEYS[study.key]
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
            raise ConfigError(f"{where}: {study.key} must be a finite number ({unit}), got {value!r}")
        if name == "altitude_m":
            # the density effect of the paper's Fig. 10: the run starts at each altitude and is
            # not stopped at the ground (sea level included), so every value runs the full time
            opts = replace(options, altitude_m=float(value), ground_altitude_m=None)
        else:
            opts = replace(options, initial_pitch_deg=float(value))
        try:
            opts.validate()
        except ConfigError as err:
            raise ConfigError(f"{where}: {err}") from err
    else:
        overrides[study.key] = value
        if study.key == "apparent_mass.model" and value == "table":
            for k in _TABLE_DROPS:
                overrides.setdefault(k, None)
    case = Case(study.key, text, value, source, overrides, opts)
    try:
        system = case.system()
        if opts.ground_altitude_m is not None and opts.altitude_m <= opts.ground_altitude_m:
            raise ConfigError(f"altitude {opts.altitude_m:g} m is at or below the ground")
        system.derived(altitude_m=opts.altitude_m)
    except ConfigError as err:
        raise ConfigError(f"{where}: {err}") from err
    return case


def plan(source: str | dict[str, Any], studies: Sequence[Study], options: SimulationOptions, *,
         base_overrides: Sequence[str] | dict[str, Any] = ()) -> list[Case]:
    """All cases of all studies, each validated (raises ConfigError naming key and value)."""
    if not studies:
        raise ConfigError("sweep: give at least one --vary dotted.key=v1,v2,...")
    base: dict[str, Any] = {}
    items = base_overrides.items() if isinstance(base_overrides, dict) else (
        (k.strip(), parse_value(v)) for k, v in (_split_set(s) for s in base_overrides))
    base.update(items)
    load_system(source, overrides=base)  # the base system itself must be valid
    return [_case(s, t, source, base, options) for s in studies for t in s.texts]


def _split_set(text: str) -> tuple[str, str]:
    if "=" not in text:
        raise ConfigError(f"--set {text!r}: expected dotted.key=value, e.g. store.mass_kg=80")
    key, value = text.split("=", 1)
    return key, value


@dataclass
class CaseResult:
    case: Case
    summary: Summary | None
    status: str  # "ok", "ground at ... s", "tumbled ...", "failed: ..."
    t: Array = field(default_factory=lambda: np.zeros(0))
    theta: Array = field(default_factory=lambda: np.zeros(0))  # rad
    alpha: Array = field(default_factory=lambda: np.zeros(0))  # rad
    descent_rate: Array = field(default_factory=lambda: np.zeros(0))  # m/s
    engine: str = ""
    am_label: str = ""  # apparent-mass model of the run

    @property
    def ok(self) -> bool:
        return self.summary is not None

    def row(self) -> dict[str, float | str]:
        nan = float("nan")
        s = self.summary
        base: dict[str, float | str] = {"study": self.case.study, "value": self.case.label}
        if s is None:
            return {**base, "steady_descent_mps": nan, "period_s": nan, "log_decrement": nan,
                    "damping_ratio": nan, "V0_mps": nan, "final_amplitude_deg": nan,
                    "max_pitch_deg": nan, "status": self.status}
        o = s.oscillation
        return {**base, "steady_descent_mps": s.steady_descent_mps, "period_s": o.period_s,
                "log_decrement": o.log_decrement, "damping_ratio": o.damping_ratio,
                "V0_mps": s.V0_mps, "final_amplitude_deg": o.amplitude_deg,
                "max_pitch_deg": s.max_pitch_deg, "status": self.status}


def run_case(case: Case) -> CaseResult:
    """Simulate one case and summarise it (a solver failure becomes status ``failed: ...``)."""
    try:
        result = simulate(case.system(), case.options)
    except SolverError as err:
        return CaseResult(case, None, f"failed: {err}")
    status = []
    if result.hit_ground:
        status.append(f"ground at {float(result.t[-1]):.1f} s")
    if result.tumbled:
        status.append(f"tumbled at {float(result.t[-1]):.1f} s")
    elif any(n.startswith("angle of attack left") for n in result.notes):
        amax = math.degrees(float(np.max(np.abs(result["alpha"]))))
        status.append(f"tumbled (|alpha| up to {amax:.0f} deg)")
    return CaseResult(case, summarize(result), "; ".join(status) or "ok", result.t,
                      result["theta"], result["alpha"], result["descent_rate"], result.engine,
                      result.system.apparent_mass.label)


def run_cases(cases: Sequence[Case], *, jobs: int = 1,
              progress: Callable[[CaseResult], None] | None = None) -> list[CaseResult]:
    """Run every case, in ``jobs`` processes when > 1; results in the order of ``cases``."""
    out: list[CaseResult | None] = [None] * len(cases)
    if jobs <= 1 or len(cases) <= 1:
        for i, c in enumerate(cases):
            out[i] = run_case(c)
            if progress is not None:
                progress(out[i])  # type: ignore[arg-type]
    else:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            futures = {pool.submit(run_case, c): i for i, c in enumerate(cases)}
            for fut in as_completed(futures):
                res = fut.result()
                out[futures[fut]] = res
                if progress is not None:
                    progress(res)
    return [r for r in out if r is not None]


def write_json(path: Path, rows: Sequence[dict[str, float | str]], meta: dict[str, Any]) -> None:
    """Rows as JSON (NaN as null)."""
    import json

    def clean(v: float | str) -> float | str | None:
        return None if isinstance(v, float) and not math.isfinite(v) else v

    doc = {"meta": meta, "rows": [{k: clean(v) for k, v in r.items()} for r in rows]}
    path.write_text(json.dumps(doc, indent=2, allow_nan=False) + "\n")


def write_rows_csv(path: Path, rows: Sequence[dict[str, float | str]]) -> None:
    """Rows as CSV (full precision, NaN as ``nan``)."""
    import csv

    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        for r in rows:
            w.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in r.items()})
