"""The shipped real logs (bags/ncsu_firm, imported with config/import_maps/firm.yaml): the import
map, the phases against the source's own analysis, the calibration on the pad (issue 18)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from parachute_ros.bag.reader import log_epoch_s, read_series, read_states
from parachute_ros.cli.calibrate import calibrate_series
from parachute_ros.cli.flight import detect_flight
from parachute_ros.cli.main import main
from parachute_ros.core.model.kinematics import rpy_matrix

FIRM = Path(__file__).resolve().parents[1] / "bags" / "ncsu_firm"
# bags/ncsu_firm/SOURCE.md, "Descent windows": main-deployment shock (FIRM clock, s)
SHOCKS = {"government_work_1_airbrakes": 76.48, "government_work_1_nosecone": 164.74,
          "jackpot_launch_3": 839.04, "jackpot_launch_4": 3408.63}


def test_the_firm_map_imports_units_axes_states_and_the_clock(tmp_path: Path) -> None:
    header = ("state_letter,timestamp_seconds,temperature_celsius,pressure_pascals,raw_acceleration_x_gs,"
              "raw_acceleration_y_gs,raw_acceleration_z_gs,raw_angular_rate_x_deg_per_s,"
              "raw_angular_rate_y_deg_per_s,raw_angular_rate_z_deg_per_s")
    rows = ["S,3331.99485533,58.17,98387.41,-0.72505,0.69216,-0.02914,0.024,-0.167,0.049",
            "S,3332.00585533,58.17,98387.50,-0.72505,0.69216,-0.02914,0.024,-0.167,0.049",
            "F,3385.00446807,58.04,90726.36,1.48669,0.84448,-0.22869,426.10,-436.95,-170.58"]
    csv = tmp_path / "firm.csv"
    csv.write_text(header + "\n" + "\n".join(rows) + "\n")
    bag = tmp_path / "bag"
    assert main(["import-csv", str(csv), "--map", "firm", "--out", str(bag)]) == 0
    s = read_series(bag)
    assert log_epoch_s(bag) == 0.0 and s.imu.t[0] == pytest.approx(3331.99485533, abs=1e-6)
    assert s.imu.accel[2] == pytest.approx(np.array([1.48669, 0.84448, -0.22869]) * 9.80665)
    assert s.imu.gyro[2] == pytest.approx(np.radians([426.10, -436.95, -170.58]))
    assert s.baro.pressure_pa[2] == pytest.approx(90726.36)
    assert read_states(bag) == [(pytest.approx(3331.99485533), "S"), (pytest.approx(3385.00446807), "F")]


@pytest.mark.parametrize("name", sorted(SHOCKS))
def test_phases_of_the_firm_logs_match_the_source(name: str) -> None:
    bag = FIRM / name
    flight = detect_flight(bag, read_series(bag))
    assert flight is not None
    assert flight.events["main_deployment"] == pytest.approx(SHOCKS[name], abs=0.05)
    steady = {p.name: p.steady for p in flight.steady()}
    assert steady["drogue"][1] < SHOCKS[name] < steady["main"][0]
    names = [p.name for p in flight.phases]
    assert names[-4:] == ["ascent", "drogue", "main", "landed"]
    assert ("far_segment" in names) == (name != "jackpot_launch_3")  # the old 5 s chunk before a gap


def test_calibration_finds_the_airframe_axis_on_the_pad() -> None:
    """SOURCE.md: on the pad of jackpot 4 the specific force is about (-0.72, +0.69, -0.02) g, the
    airframe axis along (-x + y) / sqrt(2): the mounting found puts the store's +z there."""
    bag = FIRM / "jackpot_launch_4"
    cal = calibrate_series(read_series(bag))
    assert cal.mounting_rpy_deg is not None and cal.still_s is not None
    z = rpy_matrix(*np.radians(cal.mounting_rpy_deg))[2]
    assert math.degrees(math.acos(float(z @ np.array([-1.0, 1.0, 0.0]) / math.sqrt(2.0)))) < 3.0
    assert cal.gyro_bias_rps is not None and max(abs(v) for v in cal.gyro_bias_rps) < 0.01
    assert 0.3 < float(cal.baro_noise_pa) < 2.0  # BMP581 at rest; in flight it is about 10x that


def test_the_planar_estimate_of_a_spinning_log_says_so_and_its_tilt_stays_an_angle(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Jackpot 4 rolls about its axis at a median ~390 deg/s under the drogue and ~190 deg/s under
    the main (SOURCE.md: 300-600 and 100-400 deg/s): each phase reports that spin and warns that
    the pitch-plane model does not hold there; the summary's tilt is 0..180 deg even where the
    planar filter's pitch went round (it printed an RMS of 287 deg before it was wrapped)."""
    import json

    out = tmp_path / "est"
    assert main(["estimate", str(FIRM / "jackpot_launch_4"), "--system", "firm_jackpot4", "--out", str(out),
                 "--no-mcap", "--no-plots"]) == 0
    text = capsys.readouterr().out
    s = json.loads((out / "summary.json").read_text())
    spin = {k: p["spin_rate_median_dps"] for k, p in s["phases"].items()}
    assert 300.0 < spin["drogue"] < 500.0 and 100.0 < spin["main"] < 300.0
    assert all(p["rate_median_dps"] >= p["spin_rate_median_dps"] for p in s["phases"].values())
    assert text.count("pitch-plane model holds below 30 deg/s") == 2
    assert 0.0 <= s["descent"]["tilt_deg"]["rms"] <= 180.0
    assert s["descent"]["tilt_deg"]["max_abs"] <= 180.0
