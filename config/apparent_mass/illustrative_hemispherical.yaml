# ILLUSTRATIVE apparent-mass table k11(delta, alpha), k33(delta, alpha).
# No numeric table of the paper's Fig. 2a (Yavuz & Cockrell) is public (docs/model.md §3).
# This table only encodes the trend the paper describes: the coefficients are largest at small
# acceleration modulus |delta| = |dV/dt| D / V^2 (much larger than potential flow) and fall
# monotonically towards the potential-flow values of a thin hemispherical shell (k11 = 0.81,
# k33 = 2.14) as |delta| grows; they fall mildly with |alpha|. The magnitudes at small delta are
# invented to have the order of the paper's constant case (k11 = 1.3, k33 = 2.0) and above.
# Load a measured table with apparent_mass: {model: table, table: path/to/file.yaml}.
# Rows follow `delta`, columns follow `alpha_deg`; values are clamped outside the grid.
source: "illustrative trend only, see header (Yavuz, Fig. 2a, shape only)"
delta: [0.0, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0]
alpha_deg: [0, 10, 20, 30, 45, 90]
k11:
  - [1.60, 1.55, 1.48, 1.40, 1.30, 1.10]
  - [1.52, 1.47, 1.41, 1.33, 1.24, 1.05]
  - [1.42, 1.38, 1.32, 1.25, 1.17, 1.00]
  - [1.30, 1.26, 1.21, 1.15, 1.08, 0.95]
  - [1.15, 1.12, 1.08, 1.03, 0.98, 0.88]
  - [0.98, 0.96, 0.93, 0.90, 0.86, 0.80]
  - [0.88, 0.86, 0.84, 0.82, 0.80, 0.76]
  - [0.81, 0.80, 0.79, 0.78, 0.76, 0.73]
k33:
  - [3.50, 3.40, 3.25, 3.10, 2.90, 2.50]
  - [3.30, 3.21, 3.08, 2.94, 2.76, 2.40]
  - [3.05, 2.97, 2.86, 2.74, 2.59, 2.28]
  - [2.80, 2.73, 2.64, 2.54, 2.42, 2.16]
  - [2.55, 2.49, 2.42, 2.35, 2.25, 2.05]
  - [2.32, 2.28, 2.23, 2.18, 2.10, 1.95]
  - [2.20, 2.17, 2.13, 2.09, 2.03, 1.90]
  - [2.14, 2.12, 2.09, 2.06, 2.01, 1.88]
