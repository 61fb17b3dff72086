# Parameters of the stability_margins node.
# Run: stability_margins --ros-args --params-file config/stability.yaml
# Every parameter, its unit and range: msg_docs/topics.md (stability_margins parameters).
/**/stability_margins:           # any namespace (a launch file's namespace argument)
  ros__parameters:
    system: default            # system YAML or preset, as --system of `parachute-ros stability` (read-only)
    system_overrides: []       # dotted.key=value strings, as --set (read-only)
    pade_order: 3              # Pade order of the time lag, as --pade-order (used when tau > 0)
    rate_hz: 1.0               # recomputation rate, wall clock (published when a new altitude arrived)
    ground_altitude_m: 0.0     # altitude of the ground-level prediction, m MSL
    input_timeout_s: 3.0       # WARN when the estimate topic is silent this long (wall clock)
    diagnostics_period_s: 1.0
    # Levels of the "pitch stability" diagnostics. The built-in default (hemispherical canopy)
    # is dynamically unstable about alpha = 0 (growth 0.2 1/s, a bounded limit cycle in the
    # nonlinear model, as solid canopies oscillate): WARN, not ERROR, with these values.
    thresholds:
      growth_rate_warn_per_s: 0.0    # largest real part of the pitch roots above this: WARN, 1/s
      growth_rate_error_per_s: 0.5   # ... above this: ERROR, 1/s (amplitude doubles in 1.4 s)
      damping_ratio_warn: 0.05       # oscillatory mode less damped than this: WARN
      cn_alpha_margin_warn: 0.0      # dCN/dalpha - critical value below this: WARN, 1/rad
    # Learned constants: with true, stability/margins (and report) are of the system as the
    # estimator has identified it so far (its log_drag_scale, log_k11, log_k33 states applied,
    # with 1 sigma); stability/ground/ stays the system file's. false (default): exactly
    # `parachute-ros stability` of the file. learned.apparent_mass must be the estimator's
    # model.apparent_mass (the reference its log_k are relative to; with constant, learned.k11 /
    # learned.k33 = its model.k11 / model.k33).
    learned_constants: false
    learned:
      apparent_mass: paper       # paper | potential_flow | constant | system
      k11: 1.3
      k33: 2.0
    # set.*: scalar system fields changeable at runtime (ros2 param set /stability_margins
    # set.store.mass_kg 80.0); default = the system file's value. Uncomment to override:
    # set:
    #   store:
    #     mass_kg: 80.0
