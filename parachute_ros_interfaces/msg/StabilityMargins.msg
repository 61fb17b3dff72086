# Predicted pitch-plane dynamic stability of a parachute-store system at one flight condition,
# from parachute_ros's stability_margins (the linearised model at the trim, physics.md s.5).
# Reference (units, meanings): msg_docs/topics.md of parachute_ros.
#
# Every number is finite (never NaN or inf): a quantity that does not exist for this result
# (no oscillatory mode, no stabilising slope) has its has_* flag false and the value 0; a
# standard deviation that is not available is SIGMA_NOT_ESTIMATED (-1).

float64 SIGMA_NOT_ESTIMATED = -1.0

# stamp: of the altitude estimate analysed; frame_id: its frame
std_msgs/Header header
string system_name                 # the system analysed (file or preset name)
bool ground_level                  # true: computed at the fixed ground altitude, not the estimate's

# ---- the flight condition
float64 altitude                   # m above mean sea level
float64 air_density                # kg/m^3 (standard atmosphere at altitude)
float64 trim_speed                 # m/s, V0 of the vertical trim
float64 spin_rate                  # rad/s, the estimate's spin rate the margins were computed at (planar roots: the same in both planes)

# ---- roots of the linearised pitch motion
float64[] roots_real               # 1/s, real parts (> 0: grows)
float64[] roots_imag               # rad/s, imaginary parts, same order
float64 largest_real_part          # 1/s, max of roots_real
float64 largest_real_part_sigma
uint32 unstable_roots              # roots with a positive real part
bool stable                        # every root has a negative real part

# ---- the oscillatory mode (complex pair with the largest real part)
bool has_oscillatory_mode
float64 damping_ratio              # -, zeta = -Re/|root| (< 0: grows)
float64 damping_ratio_sigma
float64 damping_rate               # 1/s, -Re (> 0: decays)
float64 frequency                  # rad/s, Im
float64 period                     # s, 2 pi / Im

# ---- static slope dCN/dalpha
float64 cn_alpha                   # 1/rad, normal-force slope at the trim
float64 cn_alpha_sigma
bool has_critical_cn_alpha
float64 critical_cn_alpha          # 1/rad, smallest slope that makes the pitch motion stable
float64 cn_alpha_margin            # 1/rad, cn_alpha - critical_cn_alpha (> 0: the slope stabilises)
float64 cn_alpha_margin_sigma

# ---- Routh-Hurwitz
bool routh_hurwitz_stable
string[] routh_hurwitz_names       # e.g. A3 A2 A1 A0 A2A1-A3A0 (cubic) or the Routh array's first column
float64[] routh_hurwitz_margins    # same order; > 0: the condition holds

# ---- identified parameters the analysis used (empty: the system file's values)
string[] identified_parameters
float64[] identified_values
float64[] identified_sigmas
