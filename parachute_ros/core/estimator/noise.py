"""Process-noise densities of the descent UKF: the configured random walks plus the disturbance
budget (the stationary std of dist_u, dist_w, dist_q, :mod:`.budget`), as Q per second.

The dist states are first-order Gauss-Markov processes with correlation time tau_d
(``disturbance.tau_s``) and stationary std sigma, so their white driving density is
sigma sqrt(2 / tau_d). With ``disturbance.apparent_mass_variation`` > 0 sigma also follows the
model's apparent-mass sensitivity at the current estimate (then Q depends on the state and the
offline run takes the per-sample path).
"""

from __future__ import annotations

import math

import numpy as np

from ..dynamics import ModelParams
from ..errors import ConfigError
from ..system import System
from .budget import disturbance_std, reference_sensitivity
from .config import EstimatorConfig
from .process import ProcessModel
from .state import StateLayout
from .ukf import Array

# state -> its process_noise.<key> (units: each parameter's doc in params.py)
NOISE_NAMES = {"altitude": "altitude", "theta": "theta", "u": "u", "w": "w", "q": "q",
               "gyro_bias": "gyro_bias", "accel_bias_x": "accel_bias",
               "accel_bias_z": "accel_bias", "baro_bias": "baro_bias",
               "log_drag_scale": "drag_scale", "lag_uc": "lag", "lag_w": "lag",
               "log_k11": "apparent_mass", "log_k33": "apparent_mass"}


class ProcessNoise:
    """Densities per state (unit of the state per sqrt(s)) and the diagonal of Q per second."""

    def __init__(self, cfg: EstimatorConfig, layout: StateLayout, process: ProcessModel, *,
                 system: System, tau_s: float) -> None:
        """``system``: the filter's system (its model parameters and steady descent speed);
        ``tau_s``: Pade lag of the filter's model, s (0: none)."""
        self.cfg, self.layout, self.process = cfg, layout, process
        self.base = {name: cfg.number(f"process_noise.{key}") for name, key in NOISE_NAMES.items()}
        self.tau_d = cfg.number("disturbance.tau_s")
        #: stationary std of (dist_u m/s^2, dist_w m/s^2, dist_q rad/s^2), see :mod:`.budget`
        self.disturbance_std = self._budget(system, tau_s)
        self._qdiag: Array | None = None

    def _budget(self, system: System, tau_s: float) -> tuple[float, float, float]:
        cfg = self.cfg
        floors = (cfg.number("disturbance.u_std"), cfg.number("disturbance.w_std"),
                  cfg.number("disturbance.q_std"))
        if not self.layout.has("dist_u") or cfg.text("disturbance.budget") == "fixed":
            return floors
        h = cfg.number("disturbance.reference_altitude_m")
        try:
            sens = reference_sensitivity(
                ModelParams.from_system(system), tau_s=tau_s,
                variation=cfg.number("disturbance.motion_variation"),
                pitch_deg=cfg.number("disturbance.reference_pitch_deg"), altitude_m=h,
                speed_mps=system.derived(altitude_m=h).V0)
        except ValueError as err:
            raise ConfigError(f"disturbance.budget: motion: {err}") from err
        return disturbance_std(floors, sens)

    @property
    def constant(self) -> bool:
        """Whether Q per second is the same at every step (it depends on the state when the
        disturbance std follows the model's apparent-mass sensitivity)."""
        return not (self.layout.has("dist_u")
                    and self.cfg.number("disturbance.apparent_mass_variation") > 0.0)

    def densities(self, x: Array) -> dict[str, float]:
        """Process-noise densities at the estimate ``x``; the disturbance part may depend on it."""
        if not self.layout.has("dist_u"):
            return self.base
        out = dict(self.base)
        rel = self.cfg.number("disturbance.apparent_mass_variation")
        acc = [0.0, 0.0, 0.0]
        if rel > 0.0:
            acc = [float(v) for v in self.process.apparent_mass_sensitivity(x, rel)]
        for axis, base, ai in zip(("u", "w", "q"), self.disturbance_std, acc, strict=True):  # Gauss-Markov
            out[f"dist_{axis}"] = math.hypot(base, ai) * math.sqrt(2.0 / self.tau_d)
        return out

    def qdiag(self, x: Array) -> Array:
        """Diagonal of Q per second of prediction at the estimate ``x`` (cached when constant)."""
        if self._qdiag is not None:
            return self._qdiag
        dens = self.densities(x)
        q = np.array([dens.get(name, 0.0) ** 2 for name in self.layout.names])
        if self.constant:
            self._qdiag = q
        return q
