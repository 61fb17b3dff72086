"""Parametric studies: physical trends, table values taken from the runs, clear errors."""

from __future__ import annotations

import csv
import json
import math
import re
from pathlib import Path

import pytest

from parachute_ros.cli.main import main
from parachute_ros.core.errors import ConfigError
from parachute_ros.core.model.system import load_system
from parachute_ros.core.simulation.analysis import summarize
from parachute_ros.core.simulation.simulate import SimulationOptions, simulate
from parachute_ros.core.simulation.sweep import parse_vary, plan, run_cases

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def test_heavier_store_descends_faster_and_the_table_holds_the_values_of_the_runs(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "sweep"
    rc = main(["sweep", "--system", "cruciform_4to1", "--vary", "store.mass_kg=40,80",
               "--duration", "20", "--out", str(out)])
    assert rc == 0
    printed = capsys.readouterr().out
    rows = json.loads((out / "summary.json").read_text())["rows"]
    assert [(r["study"], r["value"], r["status"]) for r in rows] == [
        ("store.mass_kg", "40", "ok"), ("store.mass_kg", "80", "ok")]
    v40, v80 = rows[0]["steady_descent_mps"], rows[1]["steady_descent_mps"]
    assert v80 > v40
    # terminal speed ~ sqrt(total mass): canopy 3 kg + lines 0.6 kg + store
    assert v80 / v40 == pytest.approx(math.sqrt(83.6 / 43.6), rel=0.01)
    # the table holds exactly what the analysis of the same runs gives
    opts = SimulationOptions(duration_s=20.0, stop_beyond_tables=True)
    for row, mass in zip(rows, (40, 80), strict=True):
        s = summarize(simulate(load_system("cruciform_4to1", overrides={"store.mass_kg": mass}), opts))
        assert row["steady_descent_mps"] == s.steady_descent_mps
        assert row["period_s"] == s.oscillation.period_s
        assert row["log_decrement"] == s.oscillation.log_decrement
        assert f"{s.steady_descent_mps:.4g}" in printed
    with (out / "summary.csv").open() as fh:
        csv_rows = list(csv.DictReader(fh))
    assert [float(r["steady_descent_mps"]) for r in csv_rows] == [v40, v80]
    assert (out / "store.mass_kg.png").read_bytes()[:8] == PNG_MAGIC
    # a positive decrement: the cruciform 4:1 oscillation decays
    assert all(r["log_decrement"] > 0 for r in rows)


def test_each_vary_is_one_study_at_base_values() -> None:
    studies = [parse_vary("lines.length_m=4,8"), parse_vary("altitude=3000"),
               parse_vary("apparent_mass.model=constant,table")]
    cases = plan("hemispherical", studies, SimulationOptions(duration_s=3.0))
    assert [(c.study, c.label) for c in cases] == [
        ("lines.length_m", "4"), ("lines.length_m", "8"), ("altitude", "3000"),
        ("apparent_mass.model", "constant"), ("apparent_mass.model", "table")]
    assert cases[0].overrides == {"lines.length_m": 4} and cases[0].options.altitude_m == 1000.0
    assert cases[2].overrides == {} and cases[2].options.altitude_m == 3000.0
    results = run_cases(cases[3:])
    assert [r.am_label for r in results] == ["paper", "table:illustrative_hemispherical"]
    assert results[0].summary is not None and results[1].summary is not None
    # same model at t = 0, different motion afterwards
    assert results[0].theta[0] == results[1].theta[0]
    assert abs(results[0].theta[-1] - results[1].theta[-1]) > 1e-3


@pytest.mark.parametrize("vary, message", [
    ("store.mas_kg=40,60", r"--vary store.mas_kg=40: store: unknown key 'mas_kg'"),
    ("store.mass_kg=40,heavy", r"--vary store.mass_kg=heavy: store.mass_kg: must be a number, got 'heavy'"),
    ("lines.length_m=6,-2", r"--vary lines.length_m=-2: lines.length_m: must be > 0, got -2"),
    ("altitude=0,high", r"--vary altitude=high: altitude must be a finite number \(m MSL\), got 'high'"),
    ("time_lag.tau_s=0.3,9", r"--vary time_lag.tau_s=9: time_lag.tau_s: must be <= 5, got 9"),
    ("store.mass_kg", r"--vary 'store.mass_kg': expected dotted.key=v1,v2"),
])
def test_a_bad_vary_names_the_key_and_the_value(
        vary: str, message: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["sweep", "--system", "hemispherical", "--vary", vary]) == 1
    err = capsys.readouterr().err
    assert err.startswith("parachute-ros sweep: error: ")
    assert len(re.findall(message, err)) == 1, err


def test_a_failing_run_is_reported_in_the_table_not_dropped(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # released at -950 m with no ground stop, the run leaves the standard atmosphere (-1000 m)
    rc = main(["sweep", "--system", "cruciform_4to1", "--vary", "altitude=1000,-950",
               "--duration", "12", "--out", str(tmp_path)])
    assert rc == 1
    captured = capsys.readouterr()
    rows = json.loads((tmp_path / "summary.json").read_text())["rows"]
    assert rows[0]["status"] == "ok" and rows[0]["steady_descent_mps"] > 0
    assert rows[1]["status"].startswith("failed: simulation of 'cruciform_4to1' failed")
    assert "outside the standard-atmosphere range" in rows[1]["status"]
    assert rows[1]["steady_descent_mps"] is None  # NaN written as null, no made-up number
    assert "--vary altitude=-950: failed" in captured.err


def test_existing_outputs_are_refused_without_force(tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "summary.csv").write_text("old\n")
    args = ["sweep", "--system", "cruciform_4to1", "--vary", "store.mass_kg=60", "--duration", "2",
            "--out", str(tmp_path)]
    assert main(args) == 1
    assert "summary.csv' already exists; pass --force" in capsys.readouterr().err
    assert (tmp_path / "summary.csv").read_text() == "old\n"
    assert main([*args, "--force"]) == 0


@pytest.mark.slow
def test_parallel_runs_give_the_same_table_as_serial_runs() -> None:
    cases = plan("cruciform_4to1", [parse_vary("canopy.diameter_m=5,7"), parse_vary("altitude=0,4000")],
                 SimulationOptions(duration_s=10.0))
    serial = [r.row() for r in run_cases(cases, jobs=1)]
    parallel = [r.row() for r in run_cases(cases, jobs=2)]
    assert serial == parallel
    # a bigger canopy descends slower, thinner air faster
    assert serial[1]["steady_descent_mps"] < serial[0]["steady_descent_mps"]  # type: ignore[operator]
    assert serial[3]["steady_descent_mps"] > serial[2]["steady_descent_mps"]  # type: ignore[operator]


def test_plan_needs_a_study() -> None:
    with pytest.raises(ConfigError, match="give at least one --vary"):
        plan("hemispherical", [], SimulationOptions())
