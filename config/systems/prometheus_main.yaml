# Prometheus (Western Engineering Rocketry Team, Spaceport America Cup 2022) under its MAIN,
# for the baro-only estimator on bags/prometheus_telemetrum (TeleMetrum log, t = 158..223 s).
# Known (RocketPy example notebook, see bags/prometheus_telemetrum/source/SOURCE.md):
# 16.9 kg under the canopy, main Cd = 2.2 on a 72 in canopy, cd_s = 2.2 pi 0.9144^2 = 5.78 m^2,
# deployed at 457.2 m (1500 ft) AGL.
# ASSUMED (not published): canopy type and aerodynamic shape, canopy and line masses, line
# length, store inertia and IMU position. The CT table gives CT(0) = 2.2 on the nominal area
# pi D^2 / 4 with D = 1.8288 m, i.e. CdS = 5.78 m^2 at alpha = 0; CT falls as
# 1 - 0.25 sin^2(alpha). CN is a statically stable assumed shape (slope 0.6/rad at 0).
# The drogue phase before t = 158 s is config/systems/prometheus_drogue.yaml.
name: prometheus_main
description: "Prometheus rocket (16.9 kg) under a 72 in main, CdS 5.78 m^2 (assumed shape)"
canopy:
  type: custom
  source: "assumed shape; CdS 5.78 m^2 from the RocketPy Prometheus example (Cd 2.2, 72 in)"
  diameter_m: 1.8288
  mass_kg: 0.6
  aero:
    alpha_deg: [0, 4, 8, 12, 16, 20, 25, 30, 40, 50, 60, 75, 90]
    CN: [0, 0.042, 0.082, 0.118, 0.148, 0.172, 0.195, 0.21, 0.22, 0.21, 0.19, 0.15, 0.1]
    CT: [2.2, 2.1973, 2.1895, 2.1766, 2.1583, 2.1356, 2.1017, 2.0625, 1.9727, 1.8773, 1.7875, 1.7178, 1.65]
lines:
  length_m: 4.0        # assumed
  mass_kg: 0.3
store:
  mass_kg: 16.0        # 16.9 kg total minus the assumed canopy and line masses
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
