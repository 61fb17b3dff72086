"""State layout of the descent filter.

Always present (the pitch-plane model of docs/model.md §2, origin O of the system file):

====================  ======  =====================================================
``altitude``          m       altitude of O above MSL (ENU up)
``theta``             rad     tilt of the body z axis from the downward vertical
``u``, ``w``          m/s     velocity of O along body x and z
``q``                 rad/s   pitch rate about body y
====================  ======  =====================================================

Optional, by mode and options:

* IMU (modes imu_baro, imu_only): ``gyro_bias`` (rad/s, about body y, added to q by the gyro),
  ``accel_bias_x``, ``accel_bias_z`` (m/s^2, body x/z components of the accelerometer bias).
  The gyro scale error is not estimated (an estimated scale absorbs model error, a wrong pendulum
  amplitude, instead of the sensor's 0.5 %): it is a noise term (``gyro.scale_error_std``), or,
  with ``model.consider_gyro_scale``, a *consider* state
  ``gyro_scale`` (the gyro reads (1 + gyro_scale) q + gyro_bias) that no update changes
  (:meth:`DescentEstimator._commit`): its std stays ``gyro.scale_error_std`` and its value 0;
* barometer (modes imu_baro, baro_only): ``baro_bias`` (Pa, added to the standard-atmosphere
  pressure);
* ``log_drag_scale`` (model.estimate_drag_scale): ln of a factor on the canopy force (dynamic
  pressure times CN, CT), so the scale stays positive at every sigma point;
* ``dist_u``, ``dist_w`` (m/s^2), ``dist_q`` (rad/s^2) (model.disturbance_states): model-error
  accelerations added to the model's u', w', q' in the prediction *and* in the accelerometer
  model, first-order Gauss-Markov with correlation time ``budget.DISTURBANCE_TAU_S``;
* ``log_k11``, ``log_k33`` (model.estimate_apparent_mass): ln of the filter's constant
  apparent-mass coefficients relative to the configured ones, as slowly varying parameters
  (random walks), so k = k_config exp(log_k) stays positive at every sigma point;
* ``lag_uc``, ``lag_w`` (model.time_lag = pade, system tau > 0): first-order Pade states of the
  canopy-point velocity, the lagged velocity is ``2 lag - current``.
"""

from __future__ import annotations

from dataclasses import dataclass

KINEMATIC = ("altitude", "theta", "u", "w", "q")
SENSOR_BIASES = ("gyro_bias", "accel_bias_x", "accel_bias_z", "gyro_scale", "baro_bias")


@dataclass(frozen=True)
class StateLayout:
    names: tuple[str, ...]

    @classmethod
    def build(cls, *, imu: bool, baro: bool, drag_scale: bool, lag: bool,
              disturbance: bool = False, apparent_mass: bool = False,
              gyro_scale: bool = False) -> StateLayout:
        names = list(KINEMATIC)
        if disturbance:
            names += ["dist_u", "dist_w", "dist_q"]
        if apparent_mass:
            names += ["log_k11", "log_k33"]
        if drag_scale:
            names.append("log_drag_scale")
        if lag:
            names += ["lag_uc", "lag_w"]
        # sensor biases last: see ``dynamic``
        if imu:
            names += ["gyro_bias", "accel_bias_x", "accel_bias_z"]
            if gyro_scale:
                names.append("gyro_scale")
        if baro:
            names.append("baro_bias")
        return cls(tuple(names))

    @property
    def dynamic(self) -> int:
        """Number of leading states the equations of motion depend on (all but the sensor
        biases, which come last and are random walks the dynamics never read).

        With the sigma points of a lower Cholesky factor L (X = x +- L[:, k]), column k changes
        only the states k..n-1, so the points of the bias columns k >= ``dynamic`` have the
        mean's dynamic states: the compiled kernel propagates (and evaluates the accelerometer
        model at) them once, exactly as it would each of them."""
        for i, name in enumerate(self.names):
            if name in SENSOR_BIASES:
                if any(other not in SENSOR_BIASES for other in self.names[i:]):
                    raise ValueError(f"state layout {self.names}: sensor biases must come last")
                return i
        return self.n

    @property
    def n(self) -> int:
        return len(self.names)

    def has(self, name: str) -> bool:
        return name in self.names

    def index(self, name: str) -> int:
        return self.names.index(name)

    def optional(self, name: str) -> int | None:
        return self.names.index(name) if name in self.names else None

    # fixed positions of the kinematic block
    altitude = 0
    theta = 1
    u = 2
    w = 3
    q = 4
