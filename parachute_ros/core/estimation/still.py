"""The estimate of a still store (:class:`~parachute_ros.core.sensors.still_monitor.StillMonitor`
holds): no descent filter, zero velocity at the altitude of the window's pressure (behaviour and
figures: docs/real_logs.md)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from parachute_ros.core.estimation.outputs import Estimate, make_estimate
from parachute_ros.core.estimation.sensors import Measurement
from parachute_ros.core.model import atmosphere
from parachute_ros.core.sensors.still import G0

if TYPE_CHECKING:
    from parachute_ros.core.estimation.estimator import DescentEstimator

VELOCITY_STD_MPS = 0.05  # std of the zero velocity reported while still, m/s


def hold_still(est: DescentEstimator, kind: str, t: float, meas: list[Measurement]) -> Estimate:
    """The estimate of a still sample: no descent filter (forgotten if one ran: a landing, a
    store lifted back), the still state in the backend, the sample counted as ``still``."""
    est.initialized = False  # a mode, not a fault: no reset counted (StillMonitor.entries)
    for m in meas:
        est._health.sensors[m.sensor].record(None, accepted=False, reason="still")
    mon = est.still
    for m in meas:
        if m.sensor == "accel":
            mon.tilt = math.atan2(float(m.z[0]), -float(m.z[1]))
    # zero velocity and rate, the altitude of the window's pressure, the accelerometer's tilt;
    # every other state at 0 with a unit variance (wind_up: 0, exactly)
    lo = est.layout
    x, P = np.zeros(lo.n), np.eye(lo.n)
    h = float(atmosphere.altitude_from_pressure(np.clip(mon.pressure(), 1000.0, 113000.0)))
    x[lo.altitude], x[lo.theta] = h, mon.tilt
    rho = float(atmosphere.density_clamped(h))
    P[lo.altitude, lo.altitude] = (est.cfg.baro.noise_std / (rho * G0)) ** 2
    P[lo.theta, lo.theta] = math.radians(2.0) ** 2
    for i in (lo.u, lo.w, lo.q):
        P[i, i] = VELOCITY_STD_MPS**2
    if (iw := lo.optional("wind_up")) is not None:  # zero descent rate: u, w carry the zero velocity
        P[iw, iw] = 0.0
    est.backend.x, est.backend.P = x, P
    est.t = t
    est._health.last_stamp = t
    return make_estimate(t, x, P, lo, est.z_c, nis={}, accepted=True, source="still")
