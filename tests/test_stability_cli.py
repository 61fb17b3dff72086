"""``parachute-ros stability`` and ``parachute-ros root-locus``: output format and errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from parachute_ros.cli.main import main
from parachute_ros.core.model.system import load_system
from parachute_ros.core.stability.margins import analyze

DERIVED = ("m", "Iyy", "z_s", "z_c", "z_a", "a11", "a33", "a55", "rho", "A", "CT0", "CN_alpha", "g")


def _json(capsys: pytest.CaptureFixture[str], *argv: str) -> dict[str, object]:
    assert main(["stability", *argv, "--json"]) == 0
    out = capsys.readouterr().out
    assert "NaN" not in out and "Infinity" not in out
    data = json.loads(out)
    assert isinstance(data, dict)
    return data


def test_json_has_the_issue_keys_with_the_right_types(capsys: pytest.CaptureFixture[str]) -> None:
    j = _json(capsys, "--system", "cruciform_4to1", "--altitude", "3000")
    eq = j["equilibrium"]
    assert isinstance(eq, dict) and all(isinstance(eq[k], float) for k in ("V0", "alpha_trim_rad", "theta_trim_rad"))
    der = j["derived"]
    assert isinstance(der, dict) and all(isinstance(der[k], float) for k in DERIVED)
    cubic = j["cubic"]
    assert isinstance(cubic, list) and len(cubic) == 4 and all(isinstance(c, float) for c in cubic)
    ev = j["eigenvalues"]
    assert isinstance(ev, list) and len(ev) == 3 and all(len(z) == 2 for z in ev)
    for k in ("heave_eigenvalue", "damping_ratio", "damping_rate", "period_s", "critical_CN_alpha"):
        assert isinstance(j[k], float), k
    assert isinstance(j["stable"], bool) and j["stable"] is True
    rh = j["routh_hurwitz"]
    assert isinstance(rh, dict) and rh["stable"] is True
    assert set(rh["margins"]) == {"A3", "A2", "A1", "A0", "A2A1-A3A0"}
    # the same object the library gives (what the ROS node publishes)
    ref = analyze(load_system("cruciform_4to1"), altitude_m=3000.0).to_json_dict()
    assert j == json.loads(json.dumps(ref))
    assert der["rho"] == pytest.approx(0.909254, rel=1e-5)


def test_undefined_values_are_null_not_nan(capsys: pytest.CaptureFixture[str]) -> None:
    # short lines and a 12 times steeper CN table (CN_alpha = 14.6/rad): all three pitch roots are
    # real (no oscillation), so period and damping of the oscillatory pair are undefined -> null
    j = _json(capsys, "--system", "cruciform_4to1", "--set", "lines.length_m=3.5",
              "--set", "canopy.aero.CN=[0,1.02,1.98,2.82,3.48,3.96,4.32,4.5,4.62,4.5,4.2,3.36,2.4]")
    ev = j["eigenvalues"]
    assert isinstance(ev, list) and all(z[1] == 0.0 for z in ev)
    assert j["period_s"] is None and j["damping_ratio"] is None and j["damping_rate"] is None
    assert any("no oscillatory pitch pair" in n for n in j["notes"])  # type: ignore[union-attr]


def test_set_override_changes_the_result(capsys: pytest.CaptureFixture[str]) -> None:
    a = _json(capsys, "--system", "ringslot")
    b = _json(capsys, "--system", "ringslot", "--set", "apparent_mass.k33=2.6")
    assert b["derived"]["a33"] == pytest.approx(1.3 * a["derived"]["a33"])  # type: ignore[index]
    assert b["eigenvalues"] != a["eigenvalues"]


def test_bad_set_is_an_error_naming_the_field(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["stability", "--system", "ringslot", "--set", "apparent_mass.k33=abc"]) == 1
    assert "apparent_mass.k33: must be a number, got 'abc'" in capsys.readouterr().err
    assert main(["stability", "--system", "ringslot", "--set", "store.masskg=80"]) == 1
    assert "unknown key 'masskg'" in capsys.readouterr().err


def test_table_output_is_readable(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["stability", "--system", "hemispherical"]) == 0
    out = capsys.readouterr().out
    assert "critical CN_alpha 0.310539 /rad" in out
    assert "Routh-Hurwitz     no" in out
    assert "CN = 0 at 12.000 deg" in out


def test_root_locus_writes_a_png_and_refuses_to_overwrite(tmp_path: Path,
                                                          capsys: pytest.CaptureFixture[str]) -> None:
    png = tmp_path / "k33.png"
    argv = ["root-locus", "--system", "cruciform_4to1", "--vary", "apparent_mass.k33=1.6:2.6:3",
            "--cn-alpha", "0.05:2:40", "--plot", str(png)]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rows = [line.split() for line in out.splitlines()[1:4]]
    assert [float(r[0]) for r in rows] == [1.6, 2.1, 2.6]
    assert all(0.2 < float(r[1]) < 0.35 for r in rows)  # critical CN_alpha per k33
    assert main(argv) == 1
    assert "already exists" in capsys.readouterr().err


def test_root_locus_bad_range_is_named(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["root-locus", "--system", "ringslot", "--vary", "apparent_mass.k33=1:2",
                 "--plot", str(tmp_path / "x.png")]) == 1
    assert "--vary apparent_mass.k33: expected start:stop:count" in capsys.readouterr().err


def test_a_phases_file_gives_the_margins_of_each_phase(capsys: pytest.CaptureFixture[str]) -> None:
    j = _json(capsys, "--system", "prometheus", "--altitude", "1500")
    assert set(j) == {"drogue", "main"}
    for phase in ("drogue", "main"):
        own = analyze(load_system(f"prometheus_{phase}"), altitude_m=1500.0)
        assert j[phase] == own.to_json_dict()
    assert j["drogue"]["equilibrium"]["V0"] > 2.0 * j["main"]["equilibrium"]["V0"]  # type: ignore[index]
    assert main(["stability", "--system", "prometheus"]) == 0
    out = capsys.readouterr().out
    assert "phase drogue: system prometheus_drogue" in out and "phase main: system prometheus_main" in out


def test_a_command_that_needs_one_system_names_the_phases_of_a_phases_file() -> None:
    from parachute_ros.core.errors import ConfigError

    with pytest.raises(ConfigError, match=r"a phases file \(one system per flight phase: drogue: "
                                          r"prometheus_drogue, main: prometheus_main\).*--system prometheus_drogue"):
        load_system("prometheus")
