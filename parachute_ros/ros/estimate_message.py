"""``parachute_ros_interfaces/msg/DescentEstimate`` of an :class:`Estimate` (field mapping only).

The planar (pitch-plane) filter fills the fields of the 3-D model (msg_docs/topics.md) as:

* ``tilt`` = abs(pitch), ``tilt_sigma`` = ``pitch_sigma``; ``tilt_azimuth`` = 0 for pitch >= 0
  (body z leans towards ENU +x), pi otherwise, with ``SIGMA_NOT_ESTIMATED`` (the plane is fixed);
* ``total_angle_of_attack`` = abs(angle_of_attack), same sigma;
* ``v`` = 0, ``spin_rate`` = 0: not estimated (``SIGMA_NOT_ESTIMATED``); ``wind`` = (0, 0, wind_up)
  with the vertical wind state (``model.vertical_wind``; horizontal sigma ``SIGMA_NOT_ESTIMATED``),
  else (0, 0, 0), every sigma ``SIGMA_NOT_ESTIMATED``; ``descent_rate`` stays -d(altitude)/dt
  (the inertial rate: the air-relative sink minus wind_up);
* ``horizontal_air_speed`` = abs(lateral_velocity) (still air), same sigma.

The 3-D filter's estimate: :func:`spatial_descent_estimate`.

:class:`FilterState` (``names``, ``x``, ``P``): the filter's whole state (the kinematic block
altitude, theta, u, w, q first, then the parameter states of the configuration) and its n x n
covariance, row-major; the message is built right after the step that produced the estimate, so
they belong to it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np
from builtin_interfaces.msg import Time
from parachute_ros_interfaces.msg import DescentEstimate

from parachute_ros.core.estimation import Estimate
from parachute_ros.core.estimation3d.spatial_estimate import SpatialEstimate

NOT_ESTIMATED = DescentEstimate.SIGMA_NOT_ESTIMATED


class FilterState(NamedTuple):
    """The filter right after the step of an estimate: ``x`` (n,) and ``P`` (n, n) over ``names``."""

    names: Sequence[str]
    x: Any
    P: Any


def descent_estimate(e: Estimate, stamp: Time, *, world_frame: str, child_frame: str, system_name: str,
                     mode: str, state: FilterState, resets: int,
                     msg: DescentEstimate | None = None) -> DescentEstimate:
    """The message of ``e``; ``state``: the filter's after the step of ``e``. ``msg``: a message
    to fill in place of a new one."""
    m = DescentEstimate() if msg is None else msg
    m.header.stamp = stamp
    m.header.frame_id = world_frame
    m.child_frame_id = child_frame
    m.model = DescentEstimate.MODEL_PITCH_PLANE
    m.system_name = system_name
    m.altitude, m.altitude_sigma = float(e.altitude), float(e.altitude_std)
    m.pitch, m.pitch_sigma = float(e.theta), float(e.theta_std)
    m.tilt, m.tilt_sigma = abs(float(e.theta)), float(e.theta_std)
    m.tilt_azimuth, m.tilt_azimuth_sigma = (0.0 if e.theta >= 0.0 else math.pi), NOT_ESTIMATED
    m.u, m.u_sigma = float(e.u), float(e.u_std)
    m.v, m.v_sigma = 0.0, NOT_ESTIMATED
    m.w, m.w_sigma = float(e.w), float(e.w_std)
    m.speed, m.speed_sigma = float(e.speed), float(e.speed_std)
    m.descent_rate, m.descent_rate_sigma = float(e.descent_rate), float(e.descent_rate_std)
    m.lateral_velocity, m.lateral_velocity_sigma = float(e.lateral_velocity), float(e.lateral_velocity_std)
    m.horizontal_air_speed = abs(float(e.lateral_velocity))
    m.horizontal_air_speed_sigma = float(e.lateral_velocity_std)
    m.wind.x = m.wind.y = 0.0
    m.wind_sigma.x = m.wind_sigma.y = NOT_ESTIMATED
    m.wind.z = float(e.parameters.get("wind_up", 0.0))
    m.wind_sigma.z = float(e.parameters.get("wind_up_std", NOT_ESTIMATED))
    m.pitch_rate, m.pitch_rate_sigma = float(e.q), float(e.q_std)
    m.spin_rate, m.spin_rate_sigma = 0.0, NOT_ESTIMATED
    m.angle_of_attack, m.angle_of_attack_sigma = float(e.alpha), float(e.alpha_std)
    m.total_angle_of_attack, m.total_angle_of_attack_sigma = abs(float(e.alpha)), float(e.alpha_std)
    _fill_state(m, state)
    _fill_health(m, e, mode=mode, resets=resets)
    return m


def _fill_state(m: DescentEstimate, state: FilterState) -> None:
    x = np.asarray(state.x, dtype=np.float64).ravel()
    p = np.asarray(state.P, dtype=np.float64).ravel()
    n = len(state.names)
    if x.size != n or p.size != n * n:
        raise ValueError(f"state of {x.size} and covariance of {p.size} values for {n} state names")
    m.state_names = list(state.names)
    m.state = x.tolist()
    m.covariance = p.tolist()


def _fill_health(m: DescentEstimate, e: Estimate | SpatialEstimate, *, mode: str, resets: int) -> None:
    m.mode = mode
    m.source = e.source
    m.accepted = bool(e.accepted)
    m.nis_sensors = list(e.nis)
    m.nis = [float(v) for v in e.nis.values()]
    m.resets = int(resets)


def is_finite(m: DescentEstimate) -> bool:
    """Every floating-point field finite (the node withholds a message that is not)."""
    scalars = [getattr(m, f) for f, kind in m.get_fields_and_field_types().items() if kind == "double"]
    vectors = [m.wind.x, m.wind.y, m.wind.z, m.wind_sigma.x, m.wind_sigma.y, m.wind_sigma.z]
    return math.isfinite(sum(scalars) + sum(vectors) + sum(m.state) + sum(m.covariance) + sum(m.nis))


def spatial_descent_estimate(e: SpatialEstimate, stamp: Time, *, world_frame: str, child_frame: str,
                             system_name: str, state: FilterState, resets: int,
                             msg: DescentEstimate | None = None) -> DescentEstimate:
    """The message of a 3-D filter estimate (``model`` MODEL_SPATIAL). Field mapping:
    ``pitch`` = tilt (the planar meaning of the scalar topics), ``angle_of_attack`` =
    ``total_angle_of_attack`` = alpha_t, ``pitch_rate`` = q, ``lateral_velocity`` = the east
    component of the air-relative velocity; ``wind`` = (0, 0, w_up) with the horizontal wind
    ``SIGMA_NOT_ESTIMATED`` (not observable without GNSS, docs/estimator3d.md); ``state`` /
    ``covariance`` over the error state (attitude error 0 after each step)."""
    m = DescentEstimate() if msg is None else msg
    m.header.stamp = stamp
    m.header.frame_id = world_frame
    m.child_frame_id = child_frame
    m.model = DescentEstimate.MODEL_SPATIAL
    m.system_name = system_name
    for field, name in (("altitude", "altitude"), ("pitch", "tilt"), ("tilt", "tilt"),
                        ("tilt_azimuth", "tilt_azimuth"), ("u", "u"), ("v", "v"), ("w", "w"), ("speed", "speed"),
                        ("descent_rate", "descent_rate"), ("lateral_velocity", "east_air_velocity"),
                        ("horizontal_air_speed", "horizontal_air_speed"), ("pitch_rate", "q"),
                        ("spin_rate", "spin_rate"), ("angle_of_attack", "alpha_t"),
                        ("total_angle_of_attack", "alpha_t")):
        setattr(m, field, float(e.values[name]))
        setattr(m, f"{field}_sigma", float(e.stds[name]))
    # ENU heading of body z's horizontal projection: opposite the canopy's compass azimuth
    m.tilt_azimuth = math.remainder(1.5 * math.pi - float(e.values["tilt_azimuth"]), 2.0 * math.pi)
    m.wind.x = m.wind.y = 0.0
    m.wind.z = float(e.values["wind_up"])
    m.wind_sigma.x = m.wind_sigma.y = NOT_ESTIMATED
    m.wind_sigma.z = float(e.stds["wind_up"])
    _fill_state(m, state)
    _fill_health(m, e, mode="imu_baro", resets=resets)
    return m
