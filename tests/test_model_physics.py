"""Physical facts of the pitch-plane model (docs/model.md §8, checks 1, 3 and 4)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from parachute_ros.core.model import atmosphere
from parachute_ros.core.model.dynamics import ModelParams, accelerations, kinematics, kinetic_energy
from parachute_ros.core.model.system import load_system
from parachute_ros.core.simulation.simulate import SimulationOptions, simulate

STABLE_AT_ZERO = ("cruciform_2to1", "cruciform_4to1", "ringslot")


# ---- check 1: steady descent speed --------------------------------------------------------
@pytest.mark.parametrize("name", STABLE_AT_ZERO)
@pytest.mark.parametrize("h", [0.0, 1000.0, 3000.0, 5000.0])
def test_v0_formula_is_an_equilibrium(name: str, h: float) -> None:
    s = load_system(name)
    d = s.derived(altitude_m=h)
    rho = float(atmosphere.density(h))
    expected = math.sqrt(2 * d.m * d.g / (rho * d.A * d.CT0))
    assert abs(d.V0 / expected - 1.0) < 1e-12
    acc = accelerations(ModelParams.from_system(s), 0.0, 0.0, d.V0, 0.0, h)
    assert abs(float(acc.w_dot)) < 1e-10 and abs(float(acc.u_dot)) < 1e-12


@pytest.mark.parametrize("h0", [800.0, 3500.0, 6000.0])
def test_simulated_terminal_speed_equals_v0_at_the_local_altitude(h0: float) -> None:
    s = load_system("cruciform_4to1")
    opts = SimulationOptions(duration_s=15.0, altitude_m=h0, initial_pitch_deg=0.0,
                             initial_speed_mps=0.6 * s.derived(altitude_m=h0).V0, ground_altitude_m=None)
    r = simulate(s, opts)
    v0_local = s.derived(altitude_m=float(r["altitude"][-1])).V0
    assert float(r["descent_rate"][-1]) == pytest.approx(v0_local, rel=2e-3)


def test_terminal_speed_does_not_depend_on_apparent_mass() -> None:
    finals = []
    for k33 in (0.5, 4.0):
        s = load_system("cruciform_4to1", overrides={"apparent_mass.k33": k33})
        r = simulate(s, SimulationOptions(duration_s=25.0, altitude_m=1000.0, initial_pitch_deg=0.0,
                                          initial_speed_mps=4.0, ground_altitude_m=None))
        finals.append(float(r["descent_rate"][-1]) / s.derived(altitude_m=float(r["altitude"][-1])).V0)
    assert finals[0] == pytest.approx(1.0, rel=2e-3)
    assert finals[1] == pytest.approx(1.0, rel=2e-3)


# ---- check 3: energy ----------------------------------------------------------------------
def _integrate_fixed_rho(p: ModelParams, y0: list[float], rho: float, t_end: float) -> np.ndarray:
    def rhs(_t: float, y: np.ndarray) -> list[float]:
        acc = accelerations(p, y[2], y[3], y[4], y[5], y[1], rho=rho)
        xd, hd = kinematics(y[2], y[3], y[4])
        return [float(xd), float(hd), y[5], float(acc.u_dot), float(acc.w_dot), float(acc.q_dot)]

    sol = solve_ivp(rhs, (0.0, t_end), y0, method="DOP853", rtol=1e-12, atol=1e-12,
                    t_eval=np.linspace(0.0, t_end, 201))
    assert sol.success, sol.message
    return sol.y


@pytest.mark.parametrize("name", ["hemispherical", "cruciform_4to1"])
def test_kinetic_energy_is_conserved_without_external_forces(name: str) -> None:
    s = load_system(name)
    p = ModelParams.from_system(s, gravity=False, aero=False)
    rho = 1.1
    y = _integrate_fixed_rho(p, [0.0, 1000.0, 0.2, 1.5, 7.0, 0.4], rho, 10.0)
    ke = kinetic_energy(p, rho, y[3], y[4], y[5], k11=1.3, k33=2.0)
    assert np.ptp(y[5]) > 0.1  # the motion really exchanges energy between modes
    assert np.max(np.abs(ke / ke[0] - 1.0)) < 1e-10


def test_kinetic_plus_potential_energy_is_conserved_with_gravity_only() -> None:
    s = load_system("hemispherical")
    p = ModelParams.from_system(s, gravity=True, aero=False)
    rho = 1.0
    y = _integrate_fixed_rho(p, [0.0, 1000.0, 0.3, 0.5, 2.0, -0.2], rho, 10.0)
    ke = kinetic_energy(p, rho, y[3], y[4], y[5], k11=1.3, k33=2.0)
    pe = p.m * p.g * (y[1] - p.z_s * np.cos(y[2]))  # weight acts at the centre of mass
    e = ke + pe
    assert np.ptp(ke) > 100.0
    assert np.max(np.abs(e - e[0])) / np.max(np.abs(ke)) < 1e-9


def test_gyroscopic_terms_do_no_work_and_the_papers_z_signs_would() -> None:
    s = load_system("hemispherical")
    d = s.derived(altitude_m=0.0)
    rng = np.random.default_rng(7)
    u, w, q = rng.normal(size=(3, 100)) * np.array([[2.0], [8.0], [0.5]])
    m, a11, a33, S = d.m, d.a11, d.a33, d.S
    rx = -(m + a33) * q * w
    rm = -S * q * w - (a11 - a33) * u * w
    rz_kirchhoff = (m + a11) * q * u + S * q**2
    rz_paper = -(m + a11) * q * u - S * q**2  # Eq. (2) as printed, moved to the right-hand side
    power = u * rx + w * rz_kirchhoff + q * rm
    assert np.max(np.abs(power)) < 1e-9 * np.max(np.abs(u * rx))
    assert np.min(np.abs(u * rx + w * rz_paper + q * rm)) > 0.0


# ---- check 4: origin invariance -----------------------------------------------------------
@pytest.mark.parametrize("name", ["hemispherical", "cruciform_4to1"])
def test_moving_the_origin_leaves_the_motion_unchanged(name: str) -> None:
    s0 = load_system(name)
    shift = 3.0
    s1 = s0.with_origin(s0.origin_m + shift)
    th0 = math.radians(8.0)
    v = s0.derived(altitude_m=1000.0).V0
    y0 = [0.0, 1000.0, th0, -v * math.sin(th0), v * math.cos(th0), 0.0]
    # The same physical state seen from O' = O + shift (down the axis): q = 0 so equal velocity.
    y1 = [shift * math.sin(th0), 1000.0 - shift * math.cos(th0), *y0[2:]]
    opts = dict(duration_s=12.0, output_dt_s=0.05, ground_altitude_m=None, rtol=1e-10, atol=1e-10)
    r0 = simulate(s0, SimulationOptions(initial_state=tuple(y0), **opts))
    r1 = simulate(s1, SimulationOptions(initial_state=tuple(y1), **opts))
    assert np.max(np.abs(r0["theta"] - r1["theta"])) < 1e-7
    assert np.ptp(r0["theta"]) > 0.05
    # velocity of the store CG from both descriptions
    us0 = r0["u"] + r0["q"] * s0.z_store
    us1 = r1["u"] + r1["q"] * s1.z_store
    assert np.max(np.abs(us0 - us1)) < 1e-6
    assert np.max(np.abs(r0["w"] - r1["w"])) < 1e-6
    assert s1.z_s == pytest.approx(s0.z_s - shift)
