"""Margins of the system with the estimator's learned constants (core/identification/learned.py):
the exact file margins at zero log-scales, the physics of the drag and apparent-mass scales, the
linearised 1 sigma against sampling, and the refusal of a malformed filter state."""

from __future__ import annotations

import math

import numpy as np
import pytest

from parachute_ros.core.errors import ConfigError
from parachute_ros.core.identification.learned import learned_margins, learned_states, learned_system
from parachute_ros.core.model.system import load_system
from parachute_ros.core.stability.margins import analyze

ALT = 1000.0


@pytest.mark.parametrize("name", ["cruciform_4to1", "ringslot"])
def test_zero_log_scales_give_the_file_margins_exactly(name: str) -> None:
    s = load_system(name)  # constant apparent mass: k_reference None is the file's own k11, k33
    lm = learned_margins(s, {"log_drag_scale": 0.0, "log_k11": 0.0, "log_k33": 0.0},
                         np.diag([0.01, 0.04, 0.04]), altitude_m=ALT)
    assert lm.system is s
    assert lm.result.to_json_dict() == analyze(s, altitude_m=ALT).to_json_dict()
    assert lm.identified["drag_scale"] == (1.0, pytest.approx(0.1))
    k11, k33, _ = s.apparent_mass.reference_coefficients()
    assert lm.identified["k11"] == (k11, pytest.approx(0.2 * k11))
    assert lm.identified["k33"] == (k33, pytest.approx(0.2 * k33))
    assert all(lm.sigma[k] > 0.0 for k in ("largest_real_part", "damping_ratio", "cn_alpha", "cn_alpha_margin"))


def test_zero_drag_scale_on_a_table_apparent_mass_keeps_the_file() -> None:
    s = load_system("default")  # variable apparent-mass tables
    lm = learned_margins(s, {"log_drag_scale": 0.0}, [[0.0025]], altitude_m=ALT)
    assert lm.system is s and lm.result.to_json_dict() == analyze(s, altitude_m=ALT).to_json_dict()


@pytest.mark.parametrize("name", ["default", "cruciform_4to1"])
@pytest.mark.parametrize("x", [-0.3, 0.2])
def test_the_drag_scale_scales_the_whole_canopy_force(name: str, x: float) -> None:
    s = load_system(name)
    base = analyze(s, altitude_m=ALT)
    r = learned_margins(s, {"log_drag_scale": x}, [[0.0]], altitude_m=ALT).result
    # steady descent: weight = q A CT0 s, so V0 scales by exp(-x/2); the slope dCN/dalpha by exp(x)
    v0, cn_alpha, ct0 = r.trim.V0, r.derived.CN_alpha, r.derived.CT0
    assert v0 == pytest.approx(base.trim.V0 * math.exp(-x / 2), rel=1e-9)
    assert cn_alpha == pytest.approx(base.derived.CN_alpha * math.exp(x), rel=1e-9)
    assert ct0 == pytest.approx(base.derived.CT0 * math.exp(x), rel=1e-9)
    assert (r.derived.k11, r.derived.k33) == (base.derived.k11, base.derived.k33)


def test_learned_apparent_mass_is_relative_to_the_filter_reference() -> None:
    s = load_system("default")  # tables in the file; the filter's paper constants learned
    sys_k = learned_system(s, {"log_k11": -0.1, "log_k33": 0.2}, k_reference=(1.3, 2.0))
    k11, k33, k55 = sys_k.apparent_mass.reference_coefficients()
    assert (k11, k33) == (pytest.approx(1.3 * math.exp(-0.1)), pytest.approx(2.0 * math.exp(0.2)))
    assert k55 == s.apparent_mass.reference_coefficients()[2]
    r = analyze(sys_k, altitude_m=ALT)
    assert r.derived.k33 == pytest.approx(2.0 * math.exp(0.2))
    assert r.to_json_dict()["eigenvalues"] != analyze(s, altitude_m=ALT).to_json_dict()["eigenvalues"]


# default (hemispherical) with its own k11 = 1.6, k33 = 3.5; with the paper's 1.3 / 2.0 it lies
# near the bifurcation where the trim leaves alpha = 0 (a11 > a33 for some draws, see
# core/stability/linearize.py), which no linearisation follows
@pytest.mark.parametrize(("name", "k_reference"), [("cruciform_4to1", (1.3, 2.0)), ("ringslot", None),
                                                    ("default", None)])
def test_linearised_sigma_agrees_with_sampling(name: str, k_reference: tuple[float, float] | None) -> None:
    s = load_system(name)
    sd = 0.05
    cov = np.diag([sd**2] * 3)
    cov[1, 2] = cov[2, 1] = 0.3 * sd**2
    lm = learned_margins(s, {"log_drag_scale": 0.05, "log_k11": 0.0, "log_k33": -0.1}, cov,
                         altitude_m=ALT, k_reference=k_reference, samples=300, seed=3)
    for k in ("largest_real_part", "damping_ratio", "cn_alpha", "cn_alpha_margin"):
        p = lm.propagation[k]
        assert p["samples"] == 300
        assert p["std_linearized"] == pytest.approx(p["std_sampled"], rel=0.2), (k, p)
        assert lm.sigma[k] == p["std_linearized"]
    # dCN/dalpha depends on the drag scale alone: sigma = slope x sigma(log_drag_scale)
    assert lm.sigma["cn_alpha"] == pytest.approx(abs(lm.result.derived.CN_alpha) * sd, rel=1e-4)


def test_learned_states_picks_the_block_and_refuses_malformed_states() -> None:
    names = ["altitude", "theta", "log_k11", "log_k33", "log_drag_scale"]
    p = np.diag([4.0, 0.01, 0.09, 0.04, 0.0025])
    p[2, 3] = p[3, 2] = 0.01
    scales, block = learned_states(names, [1000.0, 0.1, -0.1, 0.2, 0.05], p.ravel())
    assert scales == {"log_drag_scale": 0.05, "log_k11": -0.1, "log_k33": 0.2}
    assert block.tolist() == [[0.0025, 0.0, 0.0], [0.0, 0.09, 0.01], [0.0, 0.01, 0.04]]
    assert learned_states(["altitude"], [1.0], [1.0]) == ({}, pytest.approx(np.zeros((0, 0))))
    with pytest.raises(ConfigError, match=r"covariance: 24 values for 5 state_names \(need 25\)"):
        learned_states(names, [0.0] * 5, p.ravel()[:24])
    with pytest.raises(ConfigError, match="state: 4 values for 5 state_names"):
        learned_states(names, [0.0] * 4, p.ravel())
    bad = p.copy()
    bad[3, 3] = math.nan
    with pytest.raises(ConfigError, match="covariance: non-finite values"):
        learned_states(names, [0.0] * 5, bad.ravel())
    bad[3, 3] = -0.1
    with pytest.raises(ConfigError, match=r"covariance: variance of log_k33 is -0.1 \(< 0\)"):
        learned_states(names, [0.0] * 5, bad.ravel())
    with pytest.raises(ConfigError, match="state: log_k11 is nan"):
        learned_states(names, [0.0, 0.0, math.nan, 0.0, 0.0], p.ravel())
    with pytest.raises(ConfigError, match=r"state: log_drag_scale is 6.0, beyond \+-5 \(a factor 148\)"):
        learned_states(names, [0.0, 0.0, 0.0, 0.0, 6.0], p.ravel())
    with pytest.raises(ConfigError, match=r"log_scales: log_k33 must be finite and within \+-5"):
        learned_system(load_system("default"), {"log_k33": 7.0})
