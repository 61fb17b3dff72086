# NCSU rocket 'jackpot' flight 3 (17.05 kg) under its MAIN, for the NCSU FIRM logs in bags/ncsu_firm (see bags/ncsu_firm/SOURCE.md).
# Known: the mass, rocket_dry_mass_kg 17.05099 (AirbrakesV2 launch_data/metadata.json).
# DERIVED (not published: no parachute data exists for these flights): the drag area
# CdS = 2 m g / (rho V^2) = 4.87 m^2 from the log's own steady descent (main ~7.8 m/s (twisted lines), rho 1.13); the
# estimator's drag-scale state corrects it.
# ASSUMED: canopy type and shape (CT(0) = 1.5 on the nominal area, CT falling as
# 1 - 0.25 sin^2(alpha); CN statically stable, slope 0.6/rad at 0), canopy and line masses,
# line length, store inertia and IMU position. The IMU mounting is found by parachute-ros calibrate.
name: firm_jackpot3_main
description: "NCSU rocket 'jackpot' flight 3 (17.05 kg) under a main, CdS 4.87 m^2 (derived from the descent; assumed shape)"
canopy:
  type: custom
  source: "assumed shape; CdS 4.87 m^2 derived from the logged steady descent"
  diameter_m: 2.0332
  mass_kg: 0.4
  aero:
    alpha_deg: [0, 4, 8, 12, 16, 20, 25, 30, 40, 50, 60, 75, 90]
    CN: [0, 0.042, 0.082, 0.118, 0.148, 0.172, 0.195, 0.21, 0.22, 0.21, 0.19, 0.15, 0.1]
    CT: [1.5, 1.4982, 1.4927, 1.4838, 1.4715, 1.4561, 1.433, 1.4062, 1.3451, 1.2799, 1.2188, 1.1501, 1.125]
lines:
  length_m: 4
  mass_kg: 0.2
store:
  mass_kg: 16.450
  inertia_kg_m2: 11.3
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
