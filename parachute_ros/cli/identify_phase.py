"""``parachute-ros identify --phase NAME``: one flight phase of each bag, and that phase's system.

The phases are detected from the data as ``estimate`` detects them
(:func:`parachute_ros.cli.flight.detect_flight`, :mod:`parachute_ros.core.evaluation.phases`:
apogee, main deployment, landing from the barometer, the logger's states and the IMU's shocks);
``--phase NAME`` keeps the samples of the *steady* window of the phase NAME (drogue, main or
descent: inflation transients and deployment shocks left out). With a phases system file
(``phases: {drogue: FILE, main: FILE}``, :mod:`parachute_ros.core.model.system_phases`) the
system identified is that phase's. The sensors are calibrated from the whole log first, as
``estimate`` does for a real log (:func:`calibrated`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from parachute_ros.core.errors import ConfigError
from parachute_ros.core.estimation.config import EstimatorConfig
from parachute_ros.core.evaluation.phases import Flight
from parachute_ros.core.model.system import System
from parachute_ros.core.sensors.series import SampleSeries


def phase_system(source: str, phase: str, *, overrides: list[str]) -> System:
    """The system of ``phase``: the phases file's entry, or the plain system file itself."""
    from parachute_ros.core.model.system_phases import load_phase_systems

    default, systems = load_phase_systems(source, overrides=overrides)
    if not systems:
        return default
    if phase not in systems:
        raise ConfigError(f"--phase {phase!r}: the phases file {source!r} has no system for it; its "
                          f"phases: {', '.join(systems)}")
    return systems[phase]


def phase_window(bag: Path, series: SampleSeries, phase: str, *, flight: Flight | None = None,
                 ) -> tuple[SampleSeries, tuple[float, float]]:
    """The samples of the steady window of the first phase named ``phase`` in ``bag`` (its phases
    ``flight``, detected when not given), and the window (s, log clock: stamps minus
    :func:`log_epoch_s`). ConfigError listing the phases found when the bag has none of that name."""
    from parachute_ros.bag.reader import log_epoch_s
    from parachute_ros.cli.flight import detect_flight

    if flight is None:
        flight = detect_flight(bag, series)
    steady = flight.steady() if flight is not None else []
    t0 = log_epoch_s(bag)
    for p in steady:
        if p.name == phase and p.steady is not None:
            a, b = p.steady
            return series.select((series.t >= a) & (series.t <= b)), (a - t0, b - t0)
    found = ", ".join(f"{p.name} ({p.steady[0] - t0:.1f}..{p.steady[1] - t0:.1f} s)"
                      for p in steady if p.steady is not None)
    if not found:
        found = ("none (no apogee, deployment or landing found: the log is one descent from its "
                 "first sample; select a window with --start/--end)")
    raise ConfigError(f"--phase {phase!r}: bag {str(bag)!r} has no steady phase of that name; "
                      f"phases found: {found}")


def calibrated(bag: Path, series: SampleSeries, cfg: EstimatorConfig, system: System, *, sensors: str | None,
               no_calibrate: bool, overrides: list[str]) -> tuple[SampleSeries, EstimatorConfig, System,
                                                                   Flight | None, dict[str, Any]]:
    """The log's series, estimator configuration and system with its sensors applied as
    ``estimate`` applies them (:func:`parachute_ros.cli.estimate_real.apply_sensors`: the noise,
    mounting and gyro bias calibrated from the log, or ``sensors``, a sensors file), the log's
    phases, and what was applied."""
    from types import SimpleNamespace

    from parachute_ros.bag.reader import log_epoch_s
    from parachute_ros.cli.estimate_real import apply_sensors
    from parachute_ros.cli.flight import detect_flight

    flight = detect_flight(bag, series)
    args = SimpleNamespace(param=[], overrides=overrides, sensors=sensors, no_calibrate=no_calibrate)
    series, cfg, systems, info = apply_sensors(args, series, cfg, [system], flight, log_epoch_s(bag))
    return series, cfg, systems[0], flight, info
