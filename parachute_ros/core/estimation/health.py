"""Health bookkeeping: per-sensor accepted/rejected counts, NIS ring buffers, resets, repairs."""

from __future__ import annotations

from collections import Counter, deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from parachute_ros.core.estimation.consistency import chi2_band

SENSORS = ("accel", "gyro", "baro", "orientation")
DIMENSIONS = {"accel": 2, "gyro": 1, "baro": 1, "orientation": 1, "imu": 6}  # imu: the 3-D filter's 6-vector


@dataclass
class SensorHealth:
    window: int
    accepted: int = 0
    rejected: Counter[str] = field(default_factory=Counter)
    consecutive_gated: int = 0
    nis: deque[float] = field(init=False)

    def __post_init__(self) -> None:
        self.nis = deque(maxlen=self.window)

    def record(self, nis: float | None, *, accepted: bool, reason: str = "gated") -> None:
        if nis is not None:
            self.nis.append(nis)
        if accepted:
            self.accepted += 1
            self.consecutive_gated = 0
        else:
            self.rejected[reason] += 1
            if reason == "gated":
                self.consecutive_gated += 1


class Health:
    def __init__(self, *, window: int, band_probability: float, sensors: tuple[str, ...] = SENSORS) -> None:
        self.sensors = {s: SensorHealth(window) for s in sensors}
        self.samples: Counter[str] = Counter()  # imu / baro samples seen
        self.sample_rejections: dict[str, Counter[str]] = {"imu": Counter(), "baro": Counter()}
        self.resets: Counter[str] = Counter()
        self.repairs = 0
        self.band_probability = band_probability
        self.last_stamp: float | None = None
        self.initializations = 0

    def clear_gating(self) -> None:
        """Forget the gated-in-a-row counts (at a reset: the fresh filter starts its own)."""
        for h in self.sensors.values():
            h.consecutive_gated = 0

    def reject_sample(self, kind: str, reason: str) -> None:
        self.sample_rejections[kind][reason] += 1

    def as_dict(self, *, initialized: bool) -> dict[str, Any]:
        sensors: dict[str, Any] = {}
        for name, h in self.sensors.items():
            values = np.asarray(h.nis, dtype=float)
            lo, hi = chi2_band(DIMENSIONS[name], self.band_probability)
            sensors[name] = {
                "accepted": h.accepted,
                "rejected": dict(h.rejected),
                "nis_count": int(values.size),
                "nis_mean": float(values.mean()) if values.size else None,
                "nis_in_band_fraction": (float(np.mean((values >= lo) & (values <= hi)))
                                         if values.size else None),
                "nis_band": [lo, hi],
            }
        return {
            "initialized": initialized,
            "initializations": self.initializations,
            "samples": dict(self.samples),
            "sample_rejections": {k: dict(v) for k, v in self.sample_rejections.items()},
            "sensors": sensors,
            "resets": sum(self.resets.values()),
            "reset_reasons": dict(self.resets),
            "repairs": self.repairs,
            "last_stamp": self.last_stamp,
        }
