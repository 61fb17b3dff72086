"""The sensor model's per-run draws as filter-state values (``core.evaluation.draws``)."""

from __future__ import annotations

import pytest

from parachute_ros.core.evaluation.draws import draw_states
from parachute_ros.core.model.system import load_system

DRAWS = {"accel_bias_t0_mps2": [0.1, 0.2, 0.3], "gyro_scale_factor": [0.001, 0.002, 0.003],
         "baro_offset_pa": 12.5, "gyro_bias_t0_radps": [0.0, 0.0, 0.0]}


@pytest.mark.parametrize(("rpy", "scale", "bias_x"), [
    ((0.0, 0.0, 0.0), 0.002, 0.1),  # store FLU = body x, -y, -z: the pitch rate is sensor y
    ((90.0, 0.0, 0.0), 0.003, 0.1),  # rolled 90 deg: the pitch rate falls on sensor z
    ((0.0, 0.0, 90.0), 0.001, -0.2),  # yawed 90 deg: pitch rate on sensor x, body x = -sensor y
])
def test_the_pitch_rate_scale_and_x_bias_follow_the_imu_mounting(
        rpy: tuple[float, float, float], scale: float, bias_x: float) -> None:
    system = load_system("hemispherical", overrides={"imu": {"mounting_rpy_deg": list(rpy)}})
    got = draw_states(DRAWS, system)
    assert got["gyro_scale"] == pytest.approx(scale, abs=1e-15)
    assert got["accel_bias_x"] == pytest.approx(bias_x, abs=1e-15)
    assert got["baro_bias"] == 12.5


def test_malformed_draws_are_named_with_their_value() -> None:
    system = load_system("hemispherical")
    with pytest.raises(ValueError, match="missing baro_offset_pa"):
        draw_states({k: v for k, v in DRAWS.items() if k != "baro_offset_pa"}, system)
    with pytest.raises(ValueError, match=r"gyro_scale_factor: expected 3 finite numbers, got \[1, 2\]"):
        draw_states({**DRAWS, "gyro_scale_factor": [1, 2]}, system)
    with pytest.raises(ValueError, match="baro_offset_pa: expected a finite number, got 'x'"):
        draw_states({**DRAWS, "baro_offset_pa": "x"}, system)
