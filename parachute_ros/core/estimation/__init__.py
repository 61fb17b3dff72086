"""Descent estimator: an unscented Kalman filter with the pitch-plane model as predictor.

    from parachute_ros.core.estimation import (DescentEstimator, EstimatorConfig,
                                              load_estimator_config, Estimate)
    cfg = load_estimator_config("config/estimator.yaml")
    est = DescentEstimator(system, cfg)
    e = est.process_imu(sample)   # or process_baro; None before initialisation

See msg_docs/estimator.md for the state, the noise terms and their defaults.
"""

from __future__ import annotations

from parachute_ros.core.estimation.config import EstimatorConfig, load_estimator_config
from parachute_ros.core.estimation.estimator import DescentEstimator
from parachute_ros.core.estimation.outputs import FIELDS, Estimate
from parachute_ros.core.estimation.params import ParameterSpec

__all__ = ["FIELDS", "DescentEstimator", "Estimate", "EstimatorConfig", "ParameterSpec",
           "load_estimator_config"]
