"""Parameters of the ``descent_estimator`` node.

Two groups, both declared with descriptions and ranges:

* the estimator's own parameters, one per entry of ``EstimatorConfig.parameter_specs()`` (the
  names of ``config/estimator.yaml``, the same file the offline ``estimate`` reads);
* the node's: ``system`` / ``system_overrides`` (read-only) and ``node.*`` (frames, output rate,
  diagnostics thresholds, input handling), in ``config/estimator_node.yaml``. They are kept out of
  ``estimator.yaml`` so that the offline tools, which refuse unknown names, can read it.

A change of an estimator parameter at runtime is validated by ``EstimatorConfig.with_updates`` and
restarts the filter with the new configuration (diagnostics: reset reason ``parameters_changed``);
``node.*`` changes take effect at once.
"""

from __future__ import annotations

from parachute_ros.core.estimation import EstimatorConfig
from parachute_ros.ros.params import Spec, spec_from_core

NODE_SPECS: tuple[Spec, ...] = (
    Spec("system", "default", "system YAML file or preset name in config/systems (as --system of "
         "the CLI)", None, read_only=True),
    Spec("system_overrides", [], "dotted.key=value overrides of the system file (as --set of the "
         "CLI), e.g. ['store.mass_kg=80']", None, read_only=True, list_kind="str_list"),
    Spec("node.model", "pitch_plane", "the filter: pitch_plane (the planar UKF of Yavuz's model, "
         "config/estimator.yaml) or spatial (the quaternion UKF on the axisymmetric 3-D model, for stores "
         "that spin and cone: docs/estimator3d.md; needs mode imu_baro)", ("pitch_plane", "spatial"),
         read_only=True),
    Spec("node.world_frame", "odom", "header.frame_id of the odometry, estimate and transform: the ENU "
         "world frame, z up = altitude above MSL (REP-105 odom)"),
    Spec("node.child_frame", "base_link", "child_frame_id of the odometry, estimate and transform: the "
         "model origin O with the FLU axes of the store frame S (REP-105 base_link)"),
    Spec("node.publish_tf", True, "publish the world_frame -> child_frame transform (the odometry pose) "
         "on /tf with each estimate message (when tf2_msgs is installed)"),
    Spec("node.output_rate_hz", 0.0, "publish at most this often in measurement time, Hz (0: every "
         "estimate, one per accepted IMU or baro sample)", (0.0, 10000.0)),
    Spec("node.estimate_rate_hz", 50.0, "the estimate topic (DescentEstimate) and /tf about this "
         "often in measurement time: with the first odometry at least 0.9 / rate after the last "
         "ones, Hz (0: with every published odometry)", (0.0, 10000.0)),
    Spec("node.marker_rate_hz", 10.0, "estimate/markers (MarkerArray) at most this often in "
         "measurement time (0.9 / rate apart), Hz (0: no markers)", (0.0, 1000.0)),
    Spec("node.diagnostics_period_s", 1.0, "period of /diagnostics (wall clock), s", (0.05, 60.0)),
    Spec("node.imu_timeout_s", 0.5, "ERROR when imu/data has been silent this long (wall clock), s",
         (0.01, 3600.0)),
    Spec("node.baro_timeout_s", 1.0, "ERROR when baro has been silent this long (wall clock), s",
         (0.01, 3600.0)),
    Spec("node.imu_min_rate_hz", 20.0, "WARN below this IMU rate (from header stamps), Hz",
         (0.0, 100000.0)),
    Spec("node.imu_max_rate_hz", 2000.0, "WARN above this IMU rate, Hz", (0.0, 100000.0)),
    Spec("node.baro_min_rate_hz", 2.0, "WARN below this barometer rate (from header stamps), Hz",
         (0.0, 100000.0)),
    Spec("node.baro_max_rate_hz", 500.0, "WARN above this barometer rate, Hz", (0.0, 100000.0)),
    Spec("node.nis_min_samples", 100, "NIS health is judged once a sensor has this many NIS "
         "values", (1.0, 1e7)),
    Spec("node.nis_mean_warn_ratio", 3.0, "WARN when a sensor's mean NIS over its recent values "
         "exceeds this multiple of the measurement dimension (its expected value): the filter is "
         "overconfident or the model wrong", (1.0, 1000.0)),
    Spec("node.rejection_warn_fraction", 0.25, "WARN when more than this fraction of a sensor's "
         "samples in the last diagnostics period were rejected", (0.0, 1.0)),
    Spec("node.reset_report_s", 10.0, "a filter reset keeps the filter status at WARN this long "
         "(wall clock), s", (0.0, 3600.0)),
    Spec("node.input_queue_depth", 500, "depth of the best-effort input subscriptions (sensor-data "
         "QoS with a deeper queue so that no sample is lost while the filter catches up)",
         (1.0, 100000.0), read_only=True),
    Spec("node.ordering", "arrival", "arrival: IMU samples processed at once, a barometer sample "
         "waits until the IMU stream reaches its stamp, a late one is fused at the filter time "
         "(node.late_baro_tolerance_s); stamp: every sample waits until the other input cannot "
         "deliver an earlier stamp (adds up to half a barometer period of latency)",
         ("arrival", "stamp"), read_only=True),
    Spec("node.late_baro_tolerance_s", 0.05, "ordering arrival: a barometer sample stamped at most "
         "this much before the filter time is fused at the filter time (counted: late_baro.fused); "
         "older ones are refused (out_of_order), s; 0: never", (0.0, 1.0)),
    Spec("node.ordering_silence_s", 0.25, "an input silent this long (wall clock) no longer holds "
         "the other's samples (ordering stamp: either input; arrival: the IMU holding barometer "
         "samples), s", (0.0, 10.0)),
    Spec("node.max_future_s", 1.0, "a sample stamped further than this ahead of the node's clock is "
         "refused (stamp_in_future; after a bag loop it is a sample of the previous pass still in the "
         "queue), s; 0: no check; not applied while the clock is 0 (no /clock yet)", (0.0, 1e6)),
    Spec("node.time_jump_threshold_s", 0.5, "a backwards jump of the node's clock larger than this "
         "resets the filter (bag looped), s", (1e-6, 1e6), read_only=True),
    Spec("node.imu_frame_id", "", "header.frame_id imu/data messages must have; '': the first "
         "frame_id received is learned and a different one later is refused (wrong_frame_id)"),
    Spec("node.baro_frame_id", "", "header.frame_id baro messages must have; '': the first frame_id "
         "received is learned and a different one later is refused (wrong_frame_id)"),
    Spec("node.max_backlog_s", 1.0, "an IMU message that waited longer than this in the input queue "
         "(rmw receive time to callback, wall clock) is dropped and counted (overload_shed), s; 0: "
         "never; barometer messages are never shed", (0.0, 3600.0)),
)

CORE_SPECS: tuple[Spec, ...] = tuple(spec_from_core(s) for s in EstimatorConfig.parameter_specs())
CORE_NAMES = frozenset(s.name for s in CORE_SPECS)
ALL_SPECS: tuple[Spec, ...] = CORE_SPECS + NODE_SPECS
