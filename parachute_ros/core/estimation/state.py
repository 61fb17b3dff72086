"""State layout of the descent filter (names, units, the option adding each: the state table of
msg_docs/estimator.md).

Always present, the pitch-plane model of docs/model.md §2 at the origin O of the system file:
``altitude`` (m MSL, ENU up), ``theta`` (rad, tilt of the body z axis from the downward
vertical), ``u``, ``w`` (m/s, velocity of O along body x and z), ``q`` (rad/s, about body y).
Then, by mode and options, the model-error accelerations ``dist_u``, ``dist_w`` (m/s^2),
``dist_q`` (rad/s^2), the log parameters ``log_k11``, ``log_k33``, ``log_drag_scale`` (a log
keeps every sigma point physical), the Pade states ``lag_uc``, ``lag_w`` (m/s; with a
second-order Pade lag also their rates ``lag_uc_rate``, ``lag_w_rate``, m/s^2), the vertical
wind ``wind_up`` (m/s, ENU up: u and w are then the velocity of O relative to the air), and the sensor
biases last: ``gyro_bias`` (rad/s), ``accel_bias_x``, ``accel_bias_z`` (m/s^2), the consider
state ``gyro_scale`` (never updated: its std stays ``gyro.scale_error_std``), ``baro_bias`` (Pa).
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
              gyro_scale: bool = False, wind_up: bool = False, lag_order: int = 1) -> StateLayout:
        """``lag_order``: order of the Pade lag (1 or 2; with ``lag``)."""
        if lag_order not in (1, 2):
            raise ValueError(f"lag_order: got {lag_order!r}; allowed: 1 or 2")
        names = list(KINEMATIC)
        if disturbance:
            names += ["dist_u", "dist_w", "dist_q"]
        if apparent_mass:
            names += ["log_k11", "log_k33"]
        if drag_scale:
            names.append("log_drag_scale")
        if lag:
            names += ["lag_uc", "lag_w"]
            if lag_order == 2:
                names += ["lag_uc_rate", "lag_w_rate"]
        if wind_up:
            names.append("wind_up")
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
