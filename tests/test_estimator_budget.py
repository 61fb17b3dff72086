"""Model-error budget of the disturbance states from the system's own motion (core/estimation/budget.py).

Physical facts: the hemispherical canopy is statically unstable at alpha = 0, so the filter's own
model keeps swinging (30-40 deg) and its apparent-mass terms matter all the time; the cruciform
4:1 is stable, a 10 deg release decays within seconds and the budget falls back to the floors.
"""

from __future__ import annotations

import pytest
from estimator_data import make_drop

from parachute_ros.core.errors import ConfigError
from parachute_ros.core.estimation import DescentEstimator, EstimatorConfig
from parachute_ros.core.estimation.budget import disturbance_std
from parachute_ros.core.model.system import load_system
from parachute_ros.core.sensors.samples import ImuSample

CFG = EstimatorConfig.defaults().with_updates({"disturbance.budget": "motion", "disturbance.u_std": 0.02,
                                               "disturbance.w_std": 0.01, "disturbance.q_std": 0.01})
FLOORS = (0.02, 0.01, 0.01)


def _budget(preset: str, **updates: object) -> tuple[float, float, float]:
    return DescentEstimator(load_system(preset), CFG.with_updates(updates)).disturbance_std


def test_an_oscillating_canopy_gets_a_budget_far_above_the_floors() -> None:
    u, w, q = _budget("hemispherical")
    assert u > 8.0 * FLOORS[0] and w > 2.0 * FLOORS[1] and q > 5.0 * FLOORS[2], (u, w, q)
    # about proportional to the assumed variation of k11/k33 (the sensitivity is ~linear)
    u2, _, q2 = _budget("hemispherical", **{"disturbance.motion_variation": 0.045})
    assert u2 / u == pytest.approx(2.0, rel=0.1) and q2 / q == pytest.approx(2.0, rel=0.1)


def test_a_stable_canopy_keeps_the_floors() -> None:
    budget = _budget("cruciform_4to1")
    assert budget == pytest.approx(FLOORS, rel=0.01)


def test_fixed_budget_and_variable_apparent_mass_use_the_floors() -> None:
    assert _budget("hemispherical", **{"disturbance.budget": "fixed"}) == FLOORS
    fixed = EstimatorConfig.defaults().with_updates({"disturbance.budget": "fixed"})
    assert DescentEstimator(load_system("hemispherical"), fixed).disturbance_std == (0.002, 0.0005, 0.002)
    # the filter's coefficients are not constants: no sensitivity to them is defined
    assert _budget("default", **{"model.apparent_mass": "system"}) == FLOORS


def test_a_tumbling_reference_model_gives_a_finite_budget() -> None:
    # the flat circular canopy with the paper's constants overturns after ~28 s of its own model
    u, w, q = _budget("flat_circular")
    assert all(0.0 < v < 10.0 for v in (u, w, q)), (u, w, q)


def test_the_initial_covariance_of_the_disturbances_is_the_budget() -> None:
    drop = make_drop("hemispherical", duration_s=0.2, seed=1)
    est = DescentEstimator(drop.filter_system, CFG)
    for s in drop.samples:
        if (est.process_imu(s) if isinstance(s, ImuSample) else est.process_baro(s)) is not None:
            break
    i = est.layout.index("dist_u")
    stds = [float(est.P[i + k, i + k]) ** 0.5 for k in range(3)]
    assert stds == pytest.approx(list(est.disturbance_std), rel=1e-6)


def test_out_of_range_reference_values_are_refused_naming_the_field() -> None:
    with pytest.raises(ConfigError, match=r"disturbance\.reference_pitch_deg"):
        CFG.with_updates({"disturbance.reference_pitch_deg": 95.0})
    with pytest.raises(ConfigError, match=r"disturbance\.budget"):
        CFG.with_updates({"disturbance.budget": "adaptive"})


def test_quadrature_of_floors_and_sensitivity() -> None:
    assert disturbance_std((0.03, 0.0, 1.0), (0.04, 0.5, 0.0)) == pytest.approx((0.05, 0.5, 1.0))
