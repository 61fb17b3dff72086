# State of a parachute-store system in descent, as estimated by parachute_ros's descent_estimator.
# Reference (units, frames, fill rules): msg_docs/topics.md of parachute_ros.
#
# Conventions
# * Every number is finite (never NaN or inf): a value a model does not estimate carries a
#   documented stand-in and the standard deviation SIGMA_NOT_ESTIMATED (-1).
# * <name>_sigma >= 0: the 1-sigma standard deviation, same unit as <name>.
# * Body axes B of the model: FRD-like, z along the symmetry axis from canopy to store, x in the
#   plane of motion. The child frame (child_frame_id) has the FLU axes of REP-103: x = body x,
#   y = -body y, z = -body z.

float64 SIGMA_NOT_ESTIMATED = -1.0

uint8 MODEL_PITCH_PLANE = 0   # planar (pitch-plane) canopy-store model (Yavuz): no spin; vertical wind only (wind.z)
uint8 MODEL_SPATIAL = 1       # 3-D model: tilt, azimuth, spin and wind estimated

# stamp: of the measurement that produced the estimate; frame_id: world frame (REP-105 odom, ENU, z up = altitude)
std_msgs/Header header
# body frame on the model origin O (REP-105 base_link), FLU axes as above
string child_frame_id
uint8 model                        # MODEL_PITCH_PLANE or MODEL_SPATIAL
string system_name                 # the system (canopy, lines, store) the filter models

# ---- position and attitude
float64 altitude                   # m above mean sea level, of the origin O (ENU z)
float64 altitude_sigma
float64 pitch                      # rad, theta: tilt of body z from the downward vertical, + towards ENU +x
float64 pitch_sigma
float64 tilt                       # rad, theta_t >= 0: angle between body z and the downward vertical
float64 tilt_sigma
float64 tilt_azimuth               # rad in (-pi, pi]: ENU heading (from +x east towards +y north) of body z's horizontal projection
float64 tilt_azimuth_sigma

# ---- velocity of O (air-relative = ground-relative when wind is not estimated)
float64 u                          # m/s, along body x
float64 u_sigma
float64 v                          # m/s, along body y
float64 v_sigma
float64 w                          # m/s, along body z (positive: towards the store, i.e. descending when hanging)
float64 w_sigma
float64 speed                      # m/s, magnitude of the velocity of O
float64 speed_sigma
float64 descent_rate               # m/s, -d(altitude)/dt (positive down)
float64 descent_rate_sigma
float64 lateral_velocity           # m/s, ENU x (east) component of the velocity of O (pitch plane)
float64 lateral_velocity_sigma
float64 horizontal_air_speed       # m/s >= 0, horizontal speed of O relative to the air
float64 horizontal_air_speed_sigma
geometry_msgs/Vector3 wind         # m/s, ENU wind velocity (air relative to ground)
geometry_msgs/Vector3 wind_sigma   # per component

# ---- rates and aerodynamic angles
float64 pitch_rate                 # rad/s, q = d(pitch)/dt, about body y
float64 pitch_rate_sigma
float64 spin_rate                  # rad/s, about the upward symmetry axis (child frame z = -body z), right-handed
float64 spin_rate_sigma
float64 angle_of_attack            # rad, alpha = atan2(u + q z_c, w) at the canopy reference point (pitch plane)
float64 angle_of_attack_sigma
float64 total_angle_of_attack      # rad, alpha_t >= 0: angle between body z and the canopy point's air velocity
float64 total_angle_of_attack_sigma

# ---- the filter's full state and covariance
string[] state_names               # n names (units: msg_docs/estimator.md), e.g. altitude theta u w q gyro_bias ...
float64[] state                    # n values, in the order of state_names
float64[] covariance               # n x n, row-major over state_names (covariance[i * n + j])

# ---- filter health
string mode                        # sensors fused: imu_baro, imu_only or baro_only
string source                      # what produced this estimate: imu, baro or init
bool accepted                      # every measurement of the sample passed the innovation gate
string[] nis_sensors               # sensors updated by this sample: accel, gyro, baro, orientation
float64[] nis                      # their normalised innovation squared (dimension: 2 accel, 1 gyro, 1 baro, 1 orientation)
uint32 resets                      # filter resets since the node started (any reason)
