"""The one-line live status of ``parachute-ros up`` (``--status``)."""

from __future__ import annotations

import io
import math

from parachute_ros.ros.live_status import ERASE, Figures, StatusLine, line


def test_the_figures_come_from_the_estimators_counts_and_the_last_report() -> None:
    f = Figures()
    f.on_filter_status(10.0, {"samples.imu": "4000", "samples.baro": "500", "intake.imu.overload_shed": "3"})
    assert f.inputs_per_s is None and f.lost == 3
    f.on_filter_status(12.0, {"samples.imu": "4800", "samples.baro": "600", "node_rejected.imu.lost_before_node": "2",
                              "intake.imu.overload_shed": "3"})
    assert f.inputs_per_s == 450.0 and f.lost == 5
    f.on_report({"critical_CN_alpha": 0.25, "derived": {"CN_alpha": 1.0}})
    f.altitude_m, f.descent_rate_m_s, f.pitch_rad = 812.44, 7.123, math.radians(-1.25)
    assert f.estimates_per_s(0.0, 0) is None and f.estimates_per_s(2.0, 900) == 450.0
    assert line(f, 450.0) == ("[up] inputs 450/s  estimates 450/s  lost 5  altitude 812.4 m  descent 7.12 m/s  "
                              "pitch -1.2 deg  margin +0.750 /rad")
    f.on_report({"critical_CN_alpha": None, "derived": {"CN_alpha": 1.0}})
    assert line(Figures(), None).endswith("margin -") and f.margin_per_rad is None


def test_the_line_is_redrawn_in_place_and_other_output_goes_above_it() -> None:
    out = io.StringIO()
    s = StatusLine(out, enabled=True)
    s.draw("[up] one")
    s.draw("[up] two")
    s.print_line("[descent_estimator] hello")
    s.draw("[up] three")
    s.clear()
    assert out.getvalue() == (f"{ERASE}[up] one{ERASE}[up] two{ERASE}[descent_estimator] hello\n"
                              f"{ERASE}[up] three{ERASE}")
    quiet = io.StringIO()
    off = StatusLine(quiet, enabled=False)
    off.draw("[up] one")
    off.print_line("text")
    assert quiet.getvalue() == "text\n"


def test_coverage_counts_the_played_samples_an_estimate_carries_the_stamp_of() -> None:
    import numpy as np

    from parachute_ros.ros.coverage import MAX_LOST_FRACTION, coverage, header_stamps

    imu = np.arange(1000, dtype=np.int64) * 2_500_000 + 10**12
    baro = imu[::8] + 1
    est = np.concatenate([imu[5:], imu[5:200], baro[1:]])  # 5 IMU samples and the first baro sample lost
    cov = coverage({"/imu/data": imu, "/baro": baro}, est, node={"published estimates": "1120"}, recorded=1119)
    assert [(i.played, i.estimated, i.lost) for i in cov.inputs] == [(1000, 995, 5), (125, 124, 1)]
    assert cov.estimates == 1119 and cov.lost == 6 and cov.ok and cov.lost_fraction < MAX_LOST_FRACTION
    assert cov.lines()[-1] == "  the recording holds 1119 of the 1120 estimates published (the recorder fell behind)"
    assert "lost 6 of 1125 samples (0.53 %): ok" in cov.lines()[3]
    worse = coverage({"/imu/data": imu}, imu[20:])
    assert not worse.ok and "FAILED: more than 1 % lost" in worse.lines()[-1]
    cdr = b"\x00\x01\x00\x00" + (5).to_bytes(4, "little") + (7).to_bytes(4, "little") + b"rest"
    assert header_stamps([cdr]).tolist() == [5_000_000_007]
