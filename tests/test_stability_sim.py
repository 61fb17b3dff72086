"""Linear predictions against the nonlinear time-domain model (docs/model.md §8 check 5, §4)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import curve_fit

from parachute_ros.core.model.system import load_system
from parachute_ros.core.simulation.simulate import SimulationOptions, simulate
from parachute_ros.core.stability.linearize import find_trim, linearize
from parachute_ros.core.stability.margins import analyze


def peaks(t: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Times and values of the positive maxima of x(t), refined by a parabola through 3 samples."""
    i = np.nonzero((x[1:-1] > x[:-2]) & (x[1:-1] >= x[2:]) & (x[1:-1] > 0.0))[0] + 1
    y0, y1, y2 = x[i - 1], x[i], x[i + 1]
    dx = 0.5 * (y0 - y2) / (y0 - 2.0 * y1 + y2)
    return t[i] + dx * (t[1] - t[0]), y1 - 0.25 * (y0 - y2) * dx


@pytest.mark.parametrize(("name", "settle_s", "duration_s"),
                         [("cruciform_2to1", 10.0, 40.0), ("ringslot", 6.0, 20.0), ("cruciform_4to1", 4.0, 12.0)])
def test_two_degree_tilt_decays_at_the_predicted_rate_and_period(name: str, settle_s: float,
                                                                 duration_s: float) -> None:
    s = load_system(name)
    res = simulate(s, SimulationOptions(duration_s=duration_s, altitude_m=1000.0, initial_pitch_deg=2.0,
                                        output_dt_s=0.005, rtol=1e-9, atol=1e-10, ground_altitude_m=None))
    tp, ap = peaks(res["t"], res["theta"])
    keep = tp > settle_s  # the real pitch root has decayed by then
    tp, ap = tp[keep], ap[keep]
    assert tp.size >= 3
    rate = -float(np.polyfit(tp, np.log(ap), 1)[0])
    period = float(np.mean(np.diff(tp)))
    # density frozen in the linear analysis: evaluate it at the altitude mid-way through the fit
    h_mid = float(np.interp(0.5 * (tp[0] + tp[-1]), res["t"], res["altitude"]))
    mode = analyze(s, altitude_m=h_mid).mode
    assert mode is not None
    assert rate == pytest.approx(mode.damping_rate, rel=0.03)
    assert period == pytest.approx(mode.period_s, rel=0.03)


def _modal_fit(t: np.ndarray, theta_deg: np.ndarray, lam: complex, real_root: float) -> np.ndarray:
    def model(tt: np.ndarray, a: float, sigma: float, omega: float, phase: float, b: float, r: float,
              c: float) -> np.ndarray:
        return a * np.exp(sigma * tt) * np.cos(omega * tt + phase) + b * np.exp(r * tt) + c

    p0 = [2.0, lam.real, lam.imag, 0.0, 0.1, real_root, 0.0]
    popt, _ = curve_fit(model, t, theta_deg, p0=p0, maxfev=20000)
    return np.asarray(popt)


@pytest.mark.parametrize(("name", "tau"), [("ringslot", 0.3), ("cruciform_4to1", 0.3)])
def test_pade_lag_roots_match_the_time_domain_lag_model(name: str, tau: float) -> None:
    s = load_system(name)
    h0 = 1000.0
    trim = find_trim(s, altitude_m=h0)
    free = analyze(s, altitude_m=h0)
    # start on the lag-free oscillatory eigenvector, 2 deg of pitch (the history before t = 0 is
    # the initial state, so the other modes are excited too: fit all of them)
    vals, vecs = np.linalg.eig(linearize(s, trim).jacobian)
    k = int(np.argmin(np.abs(vals - complex(free.eigenvalues[0]))))
    v = vecs[:, k] * (math.radians(2.0) / vecs[3, k])
    y0 = (0.0, h0, v[3].real, v[0].real, trim.w + v[1].real, v[2].real)
    res = simulate(s, SimulationOptions(duration_s=14.0, altitude_m=h0, initial_state=y0, output_dt_s=0.01,
                                        rtol=1e-9, atol=1e-10, ground_altitude_m=None, time_lag_s=tau))
    sel = res["t"] >= 1.0
    lagged = analyze(s, altitude_m=float(np.mean(res["altitude"][sel])), tau_s=tau, pade_order=3)
    lam = complex(lagged.eigenvalues[0])
    fit = _modal_fit(res["t"][sel], np.degrees(res["theta"][sel]), lam, float(lagged.eigenvalues[2].real))
    assert fit[1] == pytest.approx(lam.real, rel=0.03)
    assert fit[2] == pytest.approx(lam.imag, rel=0.01)
    # and the lag really moved the root (so the check is not the lag-free one in disguise)
    assert abs(lam.real - free.eigenvalues[0].real) > 0.15
