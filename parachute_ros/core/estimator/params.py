"""The estimator's parameters: one table of (name, default, description, range or choices).

Names are flat and dotted (``process_noise.q``) so that they map 1:1 onto ROS 2 parameters of the
``descent_estimator`` node; values are bool, int, float, str or a list of floats. Process-noise
terms are white-noise spectral densities given as a standard deviation per square root of time:
over a prediction of length dt the state receives the variance ``value**2 * dt`` (random walk on
the parameters, acceleration noise on the velocities). Angles are in radians unless the name ends
in ``_deg``. ``config/estimator.yaml`` repeats every default with the same comments.
"""

from __future__ import annotations

from typing import NamedTuple

ParamValue = bool | int | float | str | list[float]


class ParameterSpec(NamedTuple):
    name: str
    default: ParamValue
    description: str
    constraint: tuple[float, float] | tuple[str, ...]  # (min, max) for numbers, choices for str


MODES = ("imu_baro", "baro_only", "imu_only")
BACKENDS = ("compiled", "fast", "reference")
APPARENT_MASS = ("paper", "potential_flow", "constant", "system")
TIME_LAG = ("ignore", "pade")
INTEGRATORS = ("rk4", "heun")
BUDGETS = ("motion", "fixed")

_B = (0.0, 1.0)  # booleans carry a dummy numeric range

SPECS: tuple[ParameterSpec, ...] = (
    ParameterSpec("mode", "imu_baro", "sensors fused: imu_baro, baro_only (no IMU states), "
                  "imu_only (no baro-bias state; altitude from initial.altitude_m)", MODES),
    ParameterSpec("backend", "compiled", "compiled: numba kernel (core/estimator/kernel.py; "
                  "fast when numba is missing); fast: sigma points propagated as one numpy "
                  "array; reference: plain filterpy UnscentedKalmanFilter with per-sigma-point "
                  "fx/hx (identical results, see docs/performance.md)", BACKENDS),
    # ---- process model -----------------------------------------------------------------
    ParameterSpec("model.apparent_mass", "paper", "apparent mass used by the filter: paper "
                  "(constant k11=1.3, k33=2.0, Yavuz Fig. 4), potential_flow (k11=0.81, "
                  "k33=2.14), constant (model.k11, model.k33) or system (as in the system file, "
                  "variable tables iterate per sigma point)", APPARENT_MASS),
    ParameterSpec("model.k11", 1.3, "k11 with model.apparent_mass = constant", (0.0, 20.0)),
    ParameterSpec("model.k33", 2.0, "k33 with model.apparent_mass = constant", (0.0, 20.0)),
    ParameterSpec("model.time_lag", "ignore", "Polpitye time lag of the system file: ignore "
                  "(filter uses tau = 0) or pade (first-order Pade states for the lagged canopy "
                  "velocity; only when the system has tau > 0)", TIME_LAG),
    ParameterSpec("model.max_step_s", 0.01, "largest substep of the prediction, s",
                  (1e-4, 0.2)),
    ParameterSpec("model.integrator", "rk4", "integrator of the prediction: rk4 (classical, 4 "
                  "model evaluations per substep) or heun (2nd order, 2 evaluations: half the "
                  "prediction cost; see docs/performance.md for the difference it makes)",
                  INTEGRATORS),
    ParameterSpec("model.estimate_drag_scale", True, "estimate a multiplicative scale on the "
                  "canopy force (state log_drag_scale) to absorb a wrong drag area", _B),
    ParameterSpec("model.disturbance_states", True, "model-error accelerations dist_u, dist_w, "
                  "dist_q as Gauss-Markov states, in the prediction and the accelerometer model",
                  _B),
    ParameterSpec("model.estimate_apparent_mass", True, "estimate ln(k11/k11_config) and "
                  "ln(k33/k33_config) as random-walk states (constant-coefficient model with "
                  "learned coefficients)", _B),
    ParameterSpec("model.consider_gyro_scale", True, "carry the gyro scale-factor error as a "
                  "consider (Schmidt) state gyro_scale: std gyro.scale_error_std, never updated, "
                  "so its correlation over time enters the covariance without the state soaking "
                  "up model error; replaces the per-sample scale-error variance", _B),
    ParameterSpec("initial.apparent_mass_std", 0.3, "initial std of log_k11 and log_k33",
                  (1e-4, 3.0)),
    ParameterSpec("process_noise.apparent_mass", 0.01, "random walk of log_k11 and log_k33, "
                  "1/sqrt(s)", (0.0, 10.0)),
    ParameterSpec("disturbance.tau_s", 0.05, "correlation time of the model-error "
                  "accelerations, s", (0.01, 1000.0)),
    ParameterSpec("disturbance.budget", "motion", "stationary std of dist_u, dist_w, dist_q: "
                  "motion (disturbance.u_std, w_std, q_std as floors and, in quadrature, the rms "
                  "change of the model's accelerations when k11 or k33 changes by "
                  "disturbance.motion_variation, along the filter model's own descent released "
                  "at disturbance.reference_pitch_deg; core/estimator/budget.py) or fixed (the "
                  "three values themselves; raise them to 0.15, 0.05, 0.05 for a fixed budget "
                  "sized for the hemispherical)", BUDGETS),
    ParameterSpec("disturbance.motion_variation", 0.0225, "relative change of k11 / k33 whose "
                  "effect on the accelerations along the reference descent sizes the budget; "
                  "0.0225: the hemispherical model error along the true paths (0.23, 0.055 m/s^2, "
                  "0.057 rad/s^2 rms) against the sensitivity there (msg_docs/estimator.md)",
                  (0.0, 5.0)),
    ParameterSpec("disturbance.reference_pitch_deg", 10.0, "release tilt of the reference "
                  "descent, deg", (-89.0, 89.0)),
    ParameterSpec("disturbance.reference_altitude_m", 1000.0, "release altitude of the "
                  "reference descent, m MSL", (-1000.0, 32000.0)),
    ParameterSpec("disturbance.u_std", 0.002, "stationary std of dist_u (the floor with "
                  "disturbance.budget motion: model error the apparent mass does not explain; "
                  "about the cruciform 4:1's own u' error along its truth, 0.003 with the motion "
                  "term; sized for calm air: raise it in turbulence), m/s^2",
                  (0.0, 100.0)),
    ParameterSpec("disturbance.w_std", 0.0005, "stationary std of dist_w (the floor with "
                  "disturbance.budget motion; the cruciform 4:1's own w' error 0.0002, rounded "
                  "up), m/s^2",
                  (0.0, 100.0)),
    ParameterSpec("disturbance.q_std", 0.002, "stationary std of dist_q (the floor with "
                  "disturbance.budget motion; above the cruciform 4:1's own q' error 0.0004: "
                  "below 0.002 an imu_only filter's descent rate is overconfident, its speed "
                  "being seen through the model's swing only), rad/s^2",
                  (0.0, 100.0)),
    ParameterSpec("disturbance.apparent_mass_variation", 0.0, "assumed relative variation of "
                  "the true apparent mass about the filter's constants: the std of dist_i is "
                  "sqrt(budget_i^2 + d11_i^2 + d33_i^2), d_i the change of acceleration i at the "
                  "current estimate when k11 (k33) changes by this fraction", (0.0, 5.0)),
    # ---- unscented transform -------------------------------------------------------------
    ParameterSpec("ukf.alpha", 1.0, "Merwe sigma-point spread alpha (1 with kappa 0 keeps "
                  "every weight positive)", (1e-3, 1.0)),
    ParameterSpec("ukf.beta", 2.0, "Merwe beta (2 is optimal for Gaussian priors)", (0.0, 10.0)),
    ParameterSpec("ukf.kappa", 0.0, "Merwe kappa", (0.0, 10.0)),
    # ---- process noise (std per sqrt(s); variance value^2 * dt per prediction) -----------
    ParameterSpec("process_noise.altitude", 0.02, "altitude rate noise, m/s/sqrt(Hz)",
                  (0.0, 100.0)),
    ParameterSpec("process_noise.theta", 0.0, "pitch rate noise on theta' = q, "
                  "rad/s/sqrt(Hz); 0: theta' = q is exact in the pitch-plane model (q is "
                  "measured and its model error is dist_q); a random walk here has no source "
                  "and made the pitch covariance conservative (msg_docs/estimator.md)",
                  (0.0, 10.0)),
    ParameterSpec("process_noise.u", 0.0, "model-error acceleration on u (surge, body x), "
                  "m/s^2/sqrt(Hz)", (0.0, 100.0)),
    ParameterSpec("process_noise.w", 0.0, "model-error acceleration on w (heave, body z), "
                  "m/s^2/sqrt(Hz)", (0.0, 100.0)),
    ParameterSpec("process_noise.q", 0.0, "model-error angular acceleration on q, "
                  "rad/s^2/sqrt(Hz)", (0.0, 100.0)),
    ParameterSpec("process_noise.gyro_bias", 2e-5, "gyro bias random walk, rad/s/sqrt(s); "
                  "the bias_random_walk of the ICM-42688-P profile (config/sensors/"
                  "icm42688p.yaml; assumed there, the data sheet gives no bias instability)",
                  (0.0, 1.0)),
    ParameterSpec("process_noise.accel_bias", 1e-4, "accelerometer bias random walk (body x "
                  "and z), m/s^2/sqrt(s); the bias_random_walk of the ICM-42688-P profile "
                  "(config/sensors/icm42688p.yaml; assumed there)", (0.0, 10.0)),
    ParameterSpec("process_noise.baro_bias", 0.5, "barometer bias random walk, Pa/sqrt(s)",
                  (0.0, 1000.0)),
    ParameterSpec("process_noise.drag_scale", 0.005, "random walk of log_drag_scale, "
                  "1/sqrt(s)", (0.0, 1.0)),
    ParameterSpec("process_noise.lag", 0.0, "noise on the Pade lag states, m/s/sqrt(Hz)",
                  (0.0, 100.0)),
    # ---- measurements ----------------------------------------------------------------------
    ParameterSpec("accel.enabled", True, "fuse the accelerometer", _B),
    ParameterSpec("accel.noise_std", 0.05, "accelerometer noise per sample when the message "
                  "gives no covariance, m/s^2", (1e-6, 100.0)),
    ParameterSpec("accel.model_error_std", 0.0, "added to the accelerometer noise: error of "
                  "the model's specific force, m/s^2; 0 because the model error is carried by "
                  "the dist_u, dist_w, dist_q states, which the accelerometer model includes (a "
                  "value here counts it twice); for model.disturbance_states false",
                  (0.0, 100.0)),
    ParameterSpec("accel.saturation_mps2", 0.0, "an IMU sample with an accelerometer axis at "
                  "or beyond this magnitude is refused (saturated: the sensor clipped); 0: off "
                  "(parachute-ros calibrate finds the limit from the log's flat tops), m/s^2",
                  (0.0, 1e5)),
    ParameterSpec("gyro.enabled", True, "fuse the gyro (pitch axis only)", _B),
    ParameterSpec("gyro.noise_std", 0.003, "gyro noise per sample when the message gives no "
                  "covariance, rad/s", (1e-7, 10.0)),
    ParameterSpec("gyro.scale_error_std", 0.005, "gyro scale-factor error (fraction): adds "
                  "(value * measured pitch rate)^2 to the gyro variance; 0.005 = the +-0.5 % "
                  "tolerance of consumer MEMS gyros (ICM-42688-P data sheet)", (0.0, 0.5)),
    ParameterSpec("gyro.saturation_rps", 0.0, "an IMU sample with a gyro axis at or beyond "
                  "this magnitude is refused (saturated: pinned at the range); 0: off, rad/s",
                  (0.0, 1e4)),
    ParameterSpec("baro.enabled", True, "fuse the barometer", _B),
    ParameterSpec("baro.spike_pa", 500.0, "a barometer sample further than this from the median "
                  "of the last baro.spike_window_s of samples is refused (pressure_spike: an "
                  "ejection charge in the bay, a deployment shock; core/estimator/spikes.py); "
                  "0: off, Pa", (0.0, 1e6)),
    ParameterSpec("baro.spike_window_s", 0.5, "window of the spike test's median, s",
                  (0.01, 60.0)),
    ParameterSpec("baro.spike_max_s", 1.0, "a deviation lasting longer than this is a new "
                  "level, not a spike: the spike test restarts from it, s", (0.01, 600.0)),
    ParameterSpec("baro.noise_std", 3.0, "barometer noise per sample when the message gives "
                  "no (or zero) variance, Pa", (1e-3, 10000.0)),
    ParameterSpec("orientation.enabled", True, "fuse the IMU orientation when a sample "
                  "provides one", _B),
    ParameterSpec("orientation.noise_std", 0.02, "pitch noise of a provided orientation "
                  "without covariance, rad", (1e-6, 3.0)),
    # ---- initialisation (steady descent at V0) ------------------------------------------
    ParameterSpec("initial.altitude_m", 1000.0, "altitude used in imu_only mode, m MSL",
                  (-1000.0, 32000.0)),
    ParameterSpec("initial.altitude_std_m", 200.0, "its standard deviation (imu_only), m",
                  (0.1, 10000.0)),
    ParameterSpec("initial.theta_std_deg", 10.0, "pitch std after initialisation (accelerometer "
                  "tilt, or 0 without IMU): covers the angle of attack at release", (0.1, 90.0)),
    ParameterSpec("initial.flight_path_std_deg", 10.0, "std of the initial velocity direction of "
                  "O from the vertical (the steady-descent assumption holds it at 0): covers a "
                  "start in a swinging descent", (0.0, 90.0)),
    ParameterSpec("initial.speed_std_fraction", 0.15, "std of the initial speed as a fraction "
                  "of V0", (0.001, 2.0)),
    ParameterSpec("initial.q_std", 0.05, "pitch-rate std when no gyro sample is at hand, rad/s",
                  (1e-4, 10.0)),
    ParameterSpec("initial.gyro_bias_std", 0.01, "initial gyro bias std, rad/s", (1e-6, 1.0)),
    ParameterSpec("initial.accel_bias_std", 0.2, "initial accelerometer bias std, m/s^2",
                  (1e-5, 10.0)),
    ParameterSpec("initial.baro_bias_std", 200.0, "initial barometer bias std, Pa",
                  (0.01, 10000.0)),
    ParameterSpec("initial.drag_scale_std", 0.1, "initial std of log_drag_scale", (1e-4, 2.0)),
    ParameterSpec("initial.imu_window_s", 0.5, "an IMU sample at most this old seeds theta and "
                  "q at initialisation, s", (0.0, 10.0)),
    # ---- the still (not yet released) state: core/estimator/still.py ---------------------
    ParameterSpec("still.enabled", True, "recognise a store that does not move (specific force "
                  "about g, no rotation, constant pressure over still.window_s): report it as "
                  "mode still with zero velocity instead of a descent, start the descent filter "
                  "at the release; off without a barometer (imu_only)", _B),
    ParameterSpec("still.window_s", 2.0, "window over which the still criteria must hold, s",
                  (0.1, 60.0)),
    ParameterSpec("still.accel_tol_mps2", 0.5, "largest | |specific force| - g | of a still "
                  "sample, m/s^2", (0.001, 100.0)),
    ParameterSpec("still.gyro_tol_rps", 0.05, "largest rate component of a still sample, rad/s",
                  (1e-4, 10.0)),
    ParameterSpec("still.pressure_rate_pa_s", 6.0, "largest pressure trend of a still window "
                  "(6 Pa/s: about 0.5 m/s near the ground), Pa/s", (0.01, 1000.0)),
    ParameterSpec("still.velocity_std_mps", 0.05, "std of the zero velocity reported while "
                  "still, m/s", (1e-4, 10.0)),
    # ---- gating, health, limits ------------------------------------------------------------
    ParameterSpec("gating.enabled", True, "reject measurements whose NIS exceeds the "
                  "chi-square quantile", _B),
    ParameterSpec("gating.probability", 0.9999, "chi-square quantile of the gate (per "
                  "measurement dimension)", (0.5, 1.0 - 1e-12)),
    ParameterSpec("gating.max_consecutive_rejections", 200, "reset after this many gated "
                  "samples of one sensor in a row", (1.0, 1e9)),
    ParameterSpec("health.nis_window", 1000, "length of the NIS ring buffer per sensor",
                  (1.0, 1e7)),
    ParameterSpec("health.band_probability", 0.95, "two-sided chi-square band for the NIS "
                  "fraction-in-band statistic", (0.5, 0.9999)),
    ParameterSpec("limits.max_accel_mps2", 500.0, "larger specific force is rejected as "
                  "absurd, m/s^2", (1.0, 1e5)),
    ParameterSpec("limits.max_gyro_rps", 40.0, "larger angular rate is rejected, rad/s",
                  (0.1, 1e4)),
    ParameterSpec("limits.min_pressure_pa", 1000.0, "lower pressure is rejected, Pa",
                  (868.1, 1e6)),
    ParameterSpec("limits.max_pressure_pa", 113000.0, "higher pressure is rejected, Pa",
                  (868.1, 113900.0)),
    ParameterSpec("limits.max_gap_s", 2.0, "a larger gap between stamps resets the filter, s",
                  (0.01, 3600.0)),
    ParameterSpec("limits.max_speed_mps", 400.0, "a state faster than this is reset, m/s",
                  (1.0, 1e4)),
    # ---- model-free baseline (offline comparison only) -----------------------------------
    ParameterSpec("baseline.tilt_std_deg", 5.0, "accelerometer tilt noise of the baseline "
                  "pitch filter, deg", (0.01, 90.0)),
    ParameterSpec("baseline.gyro_bias_rw", 1e-4, "baseline gyro bias random walk, "
                  "rad/s/sqrt(s)", (0.0, 1.0)),
    ParameterSpec("baseline.vertical_accel_std", 1.0, "white vertical acceleration of the "
                  "baseline constant-velocity baro filter, m/s^2/sqrt(Hz)", (1e-4, 100.0)),
)

SPEC_BY_NAME: dict[str, ParameterSpec] = {s.name: s for s in SPECS}
