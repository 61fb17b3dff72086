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
