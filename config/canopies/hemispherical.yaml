# Canopy preset: hemispherical
# Assumed shape (no public CN(alpha) table for hemispherical canopies, docs/model.md §7).
# Encodes: CT0 = 0.75 on the nominal area (Knacke, Parachute Recovery Systems Design Manual,
# Table 5-1: hemispherical CD0 0.62-0.77); statically unstable at alpha = 0 (dCN/dalpha = -0.17/rad)
# and trimming at alpha = 12 deg (Knacke: oscillation +-10 to +-15 deg) with a small slope at trim,
# dCN/dalpha(12 deg) = 0.28/rad (the paper: hemispherical canopies have small dCN/dalpha about
# their equilibrium angle). CT falls as 1 - 0.25 sin^2(alpha) (assumed).
# Tables are given for alpha >= 0; CN is mirrored as an odd, CT as an even function.
type: hemispherical
source: "assumed shape, see header; CT0 range from Knacke Table 5-1"
aero:
  alpha_deg: [0, 4, 8, 12, 16, 20, 25, 30, 40, 50, 60, 75, 90]
  CN: [0, -0.012, -0.016, 0.0, 0.025, 0.055, 0.09, 0.13, 0.19, 0.23, 0.26, 0.22, 0.15]
  CT: [0.75, 0.7491, 0.7464, 0.7419, 0.7358, 0.7281, 0.7165, 0.7031, 0.6725, 0.64, 0.6094, 0.5751, 0.5625]
