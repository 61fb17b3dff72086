"""Quaternion UKF (USQUE) on the axisymmetric 3-D canopy-store model (ROS-free).

:mod:`.state` (layout, quaternion / GRP algebra), :mod:`.model` (process and measurement
models, compiled), :mod:`.ukf` (compiled USQUE), :mod:`.reference` (the plain filterpy path),
:mod:`.config` (options, filter model), :mod:`.estimator` (the filter over samples),
:mod:`.outputs` (tilt, alpha_t, spin, descent rate, ...), :mod:`.synthetic` (3-D drops with
sensor errors), :mod:`.offline` (runs over bags and series), :mod:`.baseline` (AHRS baseline).
"""

from parachute_ros.core.estimation3d import (
    _cache as _cache,  # drops stale numba cache entries before the compiled modules load
)
