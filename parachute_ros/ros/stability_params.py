"""Parameters of the ``stability_margins`` node (``config/stability.yaml``) and system building.

``system`` / ``system_overrides`` name the system exactly like ``--system`` / ``--set`` of
``parachute-ros stability``; the ``set.*`` parameters are the commonly changed scalar fields of the
system file, changeable at runtime (their defaults are the loaded file's values, ``set.store.mass_kg`` is
``--set store.mass_kg=...``). A field whose ``set.*`` value differs from the file's is passed to
``load_system`` as an override, so a node with ``set.store.mass_kg: 80`` analyses the same system as
``parachute-ros stability --set store.mass_kg=80``. ``system`` and ``system_overrides`` are
read-only (they define what the ``set.*`` defaults are). Every change at runtime is validated by
building the system and analysing it at the current altitude; a failure is refused with the
loader's or the analysis's message.
"""

from __future__ import annotations

from typing import Any

from parachute_ros.core.errors import ConfigError
from parachute_ros.core.model.system import System, load_system
from parachute_ros.ros.params import Spec, Values

# set.<dotted system field> -> getter on System (the value the file gave or implied)
SYSTEM_FIELDS: dict[str, tuple[str, Any, tuple[float, float]]] = {
    "canopy.diameter_m": ("nominal canopy diameter D, m", lambda s: s.canopy.diameter_m, (0.0, 1000.0)),
    "canopy.mass_kg": ("canopy mass, kg", lambda s: s.canopy.mass_kg, (0.0, 1e5)),
    "canopy.cp_offset_m": ("canopy centre of pressure z_c below the mouth plane, m",
                           lambda s: s.canopy.cp_offset_m, (-1000.0, 1000.0)),
    "lines.length_m": ("rigging line length, skirt to confluence, m", lambda s: s.line_length_m,
                       (0.0, 1000.0)),
    "lines.mass_kg": ("mass of the lines, kg", lambda s: s.line_mass_kg, (0.0, 1e5)),
    "store.mass_kg": ("store mass, kg", lambda s: s.store.mass_kg, (0.0, 1e6)),
    "store.inertia_kg_m2": ("store Iyy about its own CG, kg m^2", lambda s: s.store.inertia_kg_m2,
                            (0.0, 1e7)),
    "store.offset_m": ("store CG below the confluence point, m", lambda s: s.store.offset_m,
                       (-1000.0, 1000.0)),
    "store.drag_area_m2": ("store drag area CdS, m^2 (0: not modelled)",
                           lambda s: s.store.drag_area_m2, (0.0, 1e4)),
    "time_lag.tau_s": ("Polpitye time lag of the canopy force, s (0: none)",
                       lambda s: s.time_lag_s, (0.0, 5.0)),
}

BASE_SPECS: tuple[Spec, ...] = (
    Spec("system", "default", "system YAML file or preset name in config/systems (as --system of "
         "parachute-ros stability)", None, read_only=True),
    Spec("system_overrides", [], "dotted.key=value overrides of the system file (as --set), applied "
         "before the set.* parameters", None, read_only=True, list_kind="str_list"),
)

NODE_SPECS: tuple[Spec, ...] = (
    Spec("pade_order", 3, "order of the Pade approximant of the time lag (as --pade-order; used "
         "when tau > 0)", (1.0, 8.0)),
    Spec("rate_hz", 1.0, "recomputation rate (wall clock), Hz; results are published when a new "
         "altitude estimate arrived", (0.01, 50.0)),
    Spec("ground_altitude_m", 0.0, "altitude of the ground-level prediction, m MSL",
         (-500.0, 10000.0)),
    Spec("input_timeout_s", 3.0, "WARN when the estimate topic has been silent this long (wall "
         "clock), s", (0.01, 3600.0)),
    Spec("diagnostics_period_s", 1.0, "period of /diagnostics (wall clock), s", (0.05, 60.0)),
    Spec("thresholds.growth_rate_warn_per_s", 0.0, "WARN when the largest real part of the pitch "
         "roots exceeds this, 1/s (0: any instability)", (-100.0, 100.0)),
    Spec("thresholds.growth_rate_error_per_s", 0.5, "ERROR when it exceeds this, 1/s (0.5: the "
         "amplitude doubles in 1.4 s)", (-100.0, 100.0)),
    Spec("thresholds.damping_ratio_warn", 0.05, "WARN when the oscillatory pitch mode has a damping "
         "ratio below this", (-10.0, 10.0)),
    Spec("thresholds.cn_alpha_margin_warn", 0.0, "WARN when dCN/dalpha at trim exceeds its "
         "critical value by less than this, 1/rad", (-100.0, 100.0)),
    Spec("learned_constants", False, "analyse the system with the estimator's learned constants "
         "(log_drag_scale, log_k11, log_k33 of the estimate's state) on stability/margins, with "
         "their sigma; ground/ keeps the system file's"),
    Spec("learned.apparent_mass", "paper", "the estimator's model.apparent_mass, the reference of "
         "its log_k11 / log_k33: paper (1.3, 2.0), potential_flow (0.81, 2.14), constant "
         "(learned.k11, learned.k33) or system (the system file's coefficients)",
         ("paper", "potential_flow", "constant", "system")),
    Spec("learned.k11", 1.3, "the estimator's model.k11 (with learned.apparent_mass constant)",
         (0.0, 20.0)),
    Spec("learned.k33", 2.0, "the estimator's model.k33 (with learned.apparent_mass constant)",
         (0.0, 20.0)),
)


def set_specs(system: System) -> tuple[Spec, ...]:
    """``set.*`` specs whose defaults are ``system``'s values."""
    return tuple(Spec(f"set.{key}", float(getter(system)), f"{text} (default: the system file's value)",
                      rng) for key, (text, getter, rng) in SYSTEM_FIELDS.items())


def build_system(values: Values) -> tuple[System, dict[str, float]]:
    """The system of ``values`` (system, system_overrides, set.*) and the set.* overrides used."""
    base = load_system(values.text("system"), overrides=values.strings("system_overrides"))
    overrides: dict[str, float] = {}
    for key, (_, getter, _) in SYSTEM_FIELDS.items():
        name = f"set.{key}"
        if name in values and values.number(name) != float(getter(base)):
            overrides[key] = values.number(name)
    if not overrides:
        return base, overrides
    items = [*values.strings("system_overrides"), *(f"{k}={v!r}" for k, v in overrides.items())]
    try:
        return load_system(values.text("system"), overrides=items), overrides
    except ConfigError as err:
        given = ", ".join(f"set.{k}={v!r}" for k, v in overrides.items())
        raise ConfigError(f"{err} (system {values['system']!r} with {given})") from err
