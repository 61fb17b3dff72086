"""Process-noise densities of the descent UKF: the configured random walks plus the disturbance
budget (the stationary std of dist_u, dist_w, dist_q, :mod:`.budget`), as Q per second.

The dist states are first-order Gauss-Markov processes with correlation time tau_d
(``budget.DISTURBANCE_TAU_S``) and stationary std sigma, so their white driving density is
sigma sqrt(2 / tau_d). The kinematic states (altitude aside) get no noise of their own: theta' = q
is exact in the pitch-plane model and the model error of u', w', q' is carried by the dist states.
Q per second does not depend on the state.
"""

from __future__ import annotations

import math

import numpy as np

from parachute_ros.core.errors import ConfigError
from parachute_ros.core.estimation.budget import (
    DISTURBANCE_TAU_S,
    REFERENCE_ALTITUDE_M,
    disturbance_std,
    reference_sensitivity,
)
from parachute_ros.core.estimation.config import EstimatorConfig
from parachute_ros.core.estimation.kernel import Array
from parachute_ros.core.estimation.state import StateLayout
from parachute_ros.core.model.dynamics import ModelParams
from parachute_ros.core.model.system import System

BARO_BIAS_WALK = 0.5  # barometer offset random walk, Pa/sqrt(s) (weather drift over a descent)
APPARENT_MASS_WALK = 0.01  # log_k11, log_k33 random walk, 1/sqrt(s): slow learning of the coefficients


class ProcessNoise:
    """Densities per state (unit of the state per sqrt(s)) and the diagonal of Q per second."""

    def __init__(self, cfg: EstimatorConfig, layout: StateLayout, *, system: System,
                 tau_s: float) -> None:
        """``system``: the filter's system (its model parameters and steady descent speed);
        ``tau_s``: Pade lag of the filter's model, s (0: none)."""
        pn = cfg.process_noise
        #: process-noise density by state name (states not listed: none)
        self.densities: dict[str, float] = {
            "altitude": pn.altitude, "gyro_bias": pn.gyro_bias, "accel_bias_x": pn.accel_bias,
            "accel_bias_z": pn.accel_bias, "baro_bias": BARO_BIAS_WALK,
            "log_drag_scale": pn.drag_scale, "log_k11": APPARENT_MASS_WALK,
            "log_k33": APPARENT_MASS_WALK}
        #: stationary std of (dist_u m/s^2, dist_w m/s^2, dist_q rad/s^2), see :mod:`.budget`
        self.disturbance_std = _budget(cfg, layout, system, tau_s)
        if layout.has("dist_u"):
            root = math.sqrt(2.0 / DISTURBANCE_TAU_S)  # Gauss-Markov driving density
            for axis, std in zip(("u", "w", "q"), self.disturbance_std, strict=True):
                self.densities[f"dist_{axis}"] = std * root
        #: diagonal of Q per second of prediction
        self.qdiag: Array = np.array([self.densities.get(name, 0.0) ** 2 for name in layout.names])


def _budget(cfg: EstimatorConfig, layout: StateLayout, system: System,
            tau_s: float) -> tuple[float, float, float]:
    d = cfg.disturbance
    floors = (d.u_std, d.w_std, d.q_std)
    if not layout.has("dist_u") or d.budget == "fixed":
        return floors
    h = REFERENCE_ALTITUDE_M
    try:
        sens = reference_sensitivity(
            ModelParams.from_system(system), tau_s=tau_s, variation=d.motion_variation,
            pitch_deg=d.reference_pitch_deg, altitude_m=h,
            speed_mps=system.derived(altitude_m=h).V0)
    except ValueError as err:
        raise ConfigError(f"disturbance.budget: motion: {err}") from err
    return disturbance_std(floors, sens)
