"""The IMU's lever arm about the point a section turns about, fitted from its samples."""

from __future__ import annotations

import numpy as np
import pytest

from parachute_ros.core.estimation3d.lever_arm import lever_arm_from_data, with_lever_arm
from parachute_ros.core.model.kinematics import imu_point_body, sensor_from_body
from parachute_ros.core.model.system import load_system


def test_lever_arm_from_data_recovers_the_imu_offset_of_a_tumbling_section() -> None:
    """A section tumbling at up to 10 rad/s about a point 0.3 m from its IMU, under a slowly
    varying specific force (8 s period) and 0.05 m/s^2 accelerometer noise: r within 5 mm."""
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 30.0, 0.011)
    w = np.column_stack([6.0 * np.sin(2.1 * t + 0.3), 4.0 * np.cos(1.3 * t), 8.0 + 2.0 * np.sin(0.7 * t)])
    wd = np.gradient(w, t, axis=0)
    r = np.array([0.12, -0.25, 0.1])
    slow = np.column_stack([9.0 * np.sin(0.8 * t), 2.0 * np.cos(0.8 * t), -9.0 + 0.5 * np.sin(0.8 * t)])
    f = slow + np.cross(wd, r) + np.cross(w, np.cross(w, r)) + rng.normal(0.0, 0.05, (t.size, 3))
    lever = lever_arm_from_data(t, f, w)
    assert lever is not None
    np.testing.assert_allclose(lever.r_sensor_m, r, atol=5e-3)
    assert lever.explained_fraction > 0.9
    # no rotation: nothing to explain, and no offset found
    still = lever_arm_from_data(t, slow + rng.normal(0.0, 0.05, (t.size, 3)), np.zeros((t.size, 3)))
    assert still is not None and still.explained_fraction == pytest.approx(0.0, abs=1e-9)
    assert lever_arm_from_data(t[:10], f[:10], w[:10]) is None


def test_with_lever_arm_sets_the_model_imu_point() -> None:
    system = load_system("default")
    r = (0.12, -0.25, 0.1)
    moved = with_lever_arm(system, r)
    np.testing.assert_allclose(sensor_from_body(moved) @ imu_point_body(moved), r, atol=1e-12)
    assert moved.imu.mounting_rpy_deg == system.imu.mounting_rpy_deg
