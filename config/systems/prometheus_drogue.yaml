# Prometheus (Western Engineering Rocketry Team, Spaceport America Cup 2022) under its DROGUE,
# for the baro-only estimator on bags/prometheus_telemetrum (TeleMetrum log, t = 30..158 s).
# Known (RocketPy example notebook, see bags/prometheus_telemetrum/source/SOURCE.md):
# 16.9 kg under the canopy (rocket dry mass + motor dry mass), drogue Cd = 1.6 on a 24 in
# canopy, cd_s = 1.6 pi 0.3048^2 = 0.467 m^2, deployed at apogee.
# ASSUMED (not published): canopy type and aerodynamic shape, canopy and cord masses, cord
# length, store inertia and IMU position. The CT table gives CT(0) = 1.6 on the nominal area
# pi D^2 / 4 with D = 0.6096 m, i.e. CdS = 0.467 m^2 at alpha = 0; CT falls as 1 - 0.25 sin^2(alpha)
# like the shipped presets. CN is a statically stable assumed shape (slope 0.6/rad at 0), so the
# unobserved pitch states of a baro-only filter settle at alpha = 0 instead of wandering.
# The main canopy (opened at t = 158 s) is config/systems/prometheus_main.yaml.
name: prometheus_drogue
description: "Prometheus rocket (16.9 kg) under a 24 in drogue, CdS 0.467 m^2 (assumed shape)"
canopy:
  type: custom
  source: "assumed shape; CdS 0.467 m^2 from the RocketPy Prometheus example (Cd 1.6, 24 in)"
  diameter_m: 0.6096
  mass_kg: 0.15
  aero:
    alpha_deg: [0, 4, 8, 12, 16, 20, 25, 30, 40, 50, 60, 75, 90]
    CN: [0, 0.042, 0.082, 0.118, 0.148, 0.172, 0.195, 0.21, 0.22, 0.21, 0.19, 0.15, 0.1]
    CT: [1.6, 1.5981, 1.5924, 1.5830, 1.5697, 1.5532, 1.5285, 1.5, 1.4347, 1.3653, 1.3, 1.2493, 1.2]
lines:
  length_m: 5.0        # assumed shock-cord length from the drogue to the rocket
  mass_kg: 0.25
store:
  mass_kg: 16.5        # 16.9 kg total minus the assumed canopy and cord masses
  inertia_kg_m2: 5.0   # assumed
  offset_m: 0.5
  drag_area_m2: 0.0
apparent_mass:
  model: constant
  preset: paper
time_lag:
  tau_s: 0.0
imu:
  position_m: [0.0, 0.0, 0.0]
  mounting_rpy_deg: [0.0, 0.0, 0.0]
