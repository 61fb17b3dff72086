"""``parachute-ros identify --phase NAME``: the steady window of a phase detected from the data and,
with a phases system file, that phase's system; a clear error listing the phases found."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from ros_helpers import REPO

from parachute_ros.bag.reader import log_epoch_s, read_series
from parachute_ros.cli.identify_phase import phase_window
from parachute_ros.cli.main import main
from parachute_ros.core.evaluation.phases import reference_descent_rate
from parachute_ros.core.model import atmosphere
from parachute_ros.core.model.system import load_system
from parachute_ros.core.sensors.series import BAROMETER
from parachute_ros.core.stability.margins import analyze

PROMETHEUS = REPO / "bags/prometheus_telemetrum"
FOUND = "phases found: drogue (34.6..157.5 s), main (162.9..222.1 s)"


def _baro(series) -> tuple[np.ndarray, np.ndarray]:
    i = series.index[series.kind == BAROMETER]
    return series.baro.t[i], atmosphere.altitude_from_pressure(series.baro.pressure_pa[i])


def test_phase_window_keeps_the_steady_window_of_that_phase() -> None:
    series = read_series(PROMETHEUS, missing="skip")
    part, (a, b) = phase_window(PROMETHEUS, series, "main")
    t0 = log_epoch_s(PROMETHEUS)
    assert (round(a, 1), round(b, 1)) == (162.9, 222.1)
    assert len(part) > 500 and part.t[0] >= a + t0 and part.t[-1] <= b + t0
    t, h = _baro(part)
    rate = reference_descent_rate(t, h)
    assert 6.0 < float(np.nanmedian(rate)) < 7.0  # under the main (m/s); the drogue's is ~27


def test_identify_phase_main_uses_the_phase_system_and_reproduces_the_descent_rate(tmp_path: Path, capsys) -> None:
    out = tmp_path / "ident"
    rc = main(["identify", str(PROMETHEUS), "--system", "prometheus", "--phase", "main", "--params", "ct0",
               "--out", str(out), "--margin-samples", "4", "--no-plots"])
    assert rc == 0
    assert "phase main steady 162.9..222.1 s (log clock), system prometheus_main" in capsys.readouterr().out
    doc = json.loads((out / "identification.json").read_text())
    ct0 = doc["parameters"]["ct0"]
    assert ct0["identifiable"] and ct0["nominal"] == pytest.approx(2.2)  # prometheus_main's CT(0)
    assert doc["samples"] == {"accel": 0, "gyro": 0, "baro": doc["samples"]["baro"]} and doc["samples"]["baro"] > 500
    system = load_system(out / "identified.yaml")
    assert system.name == "prometheus_main_identified"
    part, _ = phase_window(PROMETHEUS, read_series(PROMETHEUS, missing="skip"), "main")
    t, h = _baro(part)
    measured = float(np.nanmedian(reference_descent_rate(t, h)))
    v0 = analyze(system, altitude_m=float(np.median(h))).trim.V0
    assert v0 == pytest.approx(measured, rel=0.05)  # the identified drag area gives the descent rate


def test_phase_errors_name_what_was_found(tmp_path: Path, capsys) -> None:
    bag = str(PROMETHEUS)
    args = ["--params", "ct0", "--margin-samples", "0", "--no-plots"]
    assert main(["identify", bag, "--system", "prometheus_main", "--phase", "ascent", "--out", str(tmp_path / "a"),
                 *args]) == 1
    assert main(["identify", bag, "--system", "prometheus", "--phase", "descent", "--out", str(tmp_path / "b"),
                 *args]) == 1
    assert main(["identify", bag, "--system", "prometheus", "--phase", "main", "--start", "170",
                 "--out", str(tmp_path / "c"), *args]) == 1
    assert main(["identify", bag, "--system", "prometheus", "--out", str(tmp_path / "d"), *args]) == 1
    err = capsys.readouterr().err
    assert ("--system 'prometheus' holds one system per flight phase (drogue, main): identify one with "
            "--phase NAME") in err
    assert f"--phase 'ascent': bag {bag!r} has no steady phase of that name; {FOUND}" in err
    assert "--phase 'descent': the phases file 'prometheus' has no system for it; its phases: drogue, main" in err
    assert "--phase 'main' selects the phase's steady window; it cannot be combined with --start/--end" in err
    assert not (tmp_path / "a" / "identification.json").exists()


JACKPOT3 = REPO / "bags/ncsu_firm/jackpot_launch_3"


def test_a_logger_stamping_imu_and_baro_together_identifies_the_drag_from_the_barometer(tmp_path: Path,
                                                                                          capsys) -> None:
    # FIRM reads both sensors at once: an IMU and a barometer sample share each stamp, and every
    # barometer innovation used to be matched to the IMU row and lost ("no information")
    out = tmp_path / "ident"
    rc = main(["identify", str(JACKPOT3), "--system", "firm_jackpot3", "--phase", "main", "--params", "ct0",
               "--mode", "baro_only", "--out", str(out), "--margin-samples", "4", "--no-plots"])
    assert rc == 0
    text = capsys.readouterr().out
    assert "sensors from the log itself (parachute-ros calibrate): {'baro.noise_std':" in text
    doc = json.loads((out / "identification.json").read_text())
    assert doc["parameters"]["ct0"]["identifiable"]
    assert doc["samples"]["accel"] == doc["samples"]["gyro"] == 0 and doc["samples"]["baro"] >= 30
    assert doc["nis_per_dimension"] < 20.0  # a missing innovation counts 100
    part, _ = phase_window(JACKPOT3, read_series(JACKPOT3, missing="skip"), "main")
    t, h = _baro(part)
    d = doc["descent_rate"]
    assert d["measured_mps"] == pytest.approx(float(np.nanmedian(reference_descent_rate(t, h))), rel=0.02)
    assert d["identified_mps"] == pytest.approx(d["measured_mps"], rel=0.05)
    assert f"steady descent {d['identified_mps']:.3f} m/s identified" in text


def test_the_pitch_plane_model_on_a_spinning_body_warns_and_a_mode_needs_its_sensors(tmp_path: Path,
                                                                                     capsys) -> None:
    args = ["--params", "ct0", "--margin-samples", "0", "--no-plots"]
    assert main(["identify", str(JACKPOT3), "--system", "firm_jackpot3", "--phase", "main",
                 "--out", str(tmp_path / "a"), *args]) == 0  # the default: IMU and barometer
    err = capsys.readouterr().err
    assert "warning: the innovations are" in err and "--mode baro_only --params ct0" in err
    assert main(["identify", str(PROMETHEUS), "--system", "prometheus", "--phase", "main", "--mode", "imu_baro",
                 "--out", str(tmp_path / "b"), *args]) == 1
    assert "--mode 'imu_baro': the bag has only baro" in capsys.readouterr().err
