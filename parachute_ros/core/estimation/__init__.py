"""Descent estimator: an unscented Kalman filter with the pitch-plane model as predictor.

    from parachute_ros.core.estimation import (DescentEstimator, EstimatorConfig,
                                              load_estimator_config, Estimate)
    cfg = load_estimator_config("config/estimator.yaml")
    est = DescentEstimator(system, cfg)
    e = est.process_imu(sample)   # or process_baro; None before initialisation

See msg_docs/estimator.md for the state, the noise terms and their defaults.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from parachute_ros.core.estimation.config import EstimatorConfig, load_estimator_config
    from parachute_ros.core.estimation.estimator import DescentEstimator
    from parachute_ros.core.estimation.outputs import FIELDS, Estimate
    from parachute_ros.core.estimation.params import ParameterSpec

__all__ = ["FIELDS", "DescentEstimator", "Estimate", "EstimatorConfig", "ParameterSpec",
           "load_estimator_config"]

# name -> submodule: imported on first use, so that importing one submodule (e.g. ``.consistency``
# from the 3-D filter) does not load the planar filter (filterpy, SciPy's statistics)
_LAZY = {"EstimatorConfig": "config", "load_estimator_config": "config", "DescentEstimator": "estimator",
         "FIELDS": "outputs", "Estimate": "outputs", "ParameterSpec": "params"}


def __getattr__(name: str) -> Any:
    if name not in _LAZY:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{_LAZY[name]}"), name)
    globals()[name] = value
    return value
