"""The one-line live status of ``parachute-ros up``, redrawn in place in a terminal.

    [up] inputs 450/s  estimates 450/s  lost 0  altitude 812.4 m  descent 7.12 m/s  pitch +1.3 deg  margin +0.842 /rad

Figures, from what the launcher's probe receives (:mod:`.probe`): inputs/s = the change of the
estimator's ``samples.imu`` + ``samples.baro`` between its last two filter statuses (per second
of wall time between their receptions); estimates/s = ``estimate/odometry`` messages received
per second; lost = ``lost_before_node`` + ``overload_shed`` of both inputs (since the node
started); the last ``estimate/altitude``, ``estimate/descent_rate`` and ``estimate/pitch``; the
margin = dCN/dalpha - critical dCN/dalpha of the last ``/stability/report`` (positive: stable).
Drawn with a carriage return and "erase line" (``\\r\\x1b[K``), so that it stays on one line;
:class:`StatusLine` erases it before other output is printed.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass, field
from typing import Any, TextIO

LOST_KEYS = ("node_rejected.imu.lost_before_node", "node_rejected.baro.lost_before_node",
             "intake.imu.overload_shed")
ERASE = "\r\x1b[K"


@dataclass
class Figures:
    """The latest values the probe received (None: nothing yet)."""

    samples: tuple[float, int] | None = None  # (wall s, samples.imu + samples.baro) of the last status
    inputs_per_s: float | None = None
    lost: int | None = None
    estimates: list[tuple[float, int]] = field(default_factory=list)  # (wall s, count) samples
    altitude_m: float | None = None
    descent_rate_m_s: float | None = None
    pitch_rad: float | None = None
    margin_per_rad: float | None = None

    def on_filter_status(self, wall: float, values: dict[str, str]) -> None:
        try:
            n = int(values.get("samples.imu", 0)) + int(values.get("samples.baro", 0))
            self.lost = sum(int(values.get(k, 0)) for k in LOST_KEYS)
        except ValueError:
            return
        if self.samples is not None and wall > self.samples[0]:
            self.inputs_per_s = (n - self.samples[1]) / (wall - self.samples[0])
        self.samples = (wall, n)

    def on_report(self, report: dict[str, Any]) -> None:
        crit = report.get("critical_CN_alpha")
        slope = report.get("derived", {}).get("CN_alpha")
        self.margin_per_rad = None if crit is None or slope is None else float(slope) - float(crit)

    def estimates_per_s(self, wall: float, count: int) -> float | None:
        self.estimates.append((wall, count))
        while len(self.estimates) > 2 and wall - self.estimates[0][0] > 2.0:
            self.estimates.pop(0)
        (w0, c0) = self.estimates[0]
        return (count - c0) / (wall - w0) if wall > w0 else None


def _fmt(value: float | None, spec: str, unit: str = "") -> str:
    return "-" if value is None or not math.isfinite(value) else f"{value:{spec}}{unit}"


def line(f: Figures, estimates_per_s: float | None) -> str:
    pitch = None if f.pitch_rad is None else math.degrees(f.pitch_rad)
    return (f"[up] inputs {_fmt(f.inputs_per_s, '.0f', '/s')}  estimates {_fmt(estimates_per_s, '.0f', '/s')}  "
            f"lost {'-' if f.lost is None else f.lost}  altitude {_fmt(f.altitude_m, '.1f', ' m')}  "
            f"descent {_fmt(f.descent_rate_m_s, '.2f', ' m/s')}  pitch {_fmt(pitch, '+.1f', ' deg')}  "
            f"margin {_fmt(f.margin_per_rad, '+.3f', ' /rad')}")


class StatusLine:
    """Draws the status line on ``out`` and keeps other output (``print_line``) off it."""

    def __init__(self, out: TextIO, *, enabled: bool) -> None:
        self.out = out
        self.enabled = enabled
        self._lock = threading.Lock()
        self._shown = False

    def draw(self, text: str) -> None:
        if not self.enabled:
            return
        with self._lock:
            self.out.write(ERASE + text)
            self.out.flush()
            self._shown = True

    def print_line(self, text: str) -> None:
        """Print ``text`` and a newline, over the status line when it is shown."""
        with self._lock:
            self.out.write((ERASE if self._shown else "") + text + "\n")
            self.out.flush()
            self._shown = False

    def clear(self) -> None:
        """Erase the status line (the cursor stays at the start of the line)."""
        with self._lock:
            if self._shown:
                self.out.write(ERASE)
                self.out.flush()
                self._shown = False
