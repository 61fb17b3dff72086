# TE Connectivity (MEAS) MS5611-01BA03 barometric pressure sensor at oversampling ratio 4096,
# as an error model for parachute_ros.core.sensors.models. Units: Pa, s, Hz.
# Source: "MS5611-01BA03 Barometric Pressure Sensor, with stainless steel cap" data sheet,
# TE Connectivity / MEAS Switzerland, table "Sensor Performances (VDD = 3 V)".
# [DS] = data-sheet figure, [assumed] = not in the data sheet.
kind: baro
name: MS5611-01BA03
datasheet: "TE Connectivity MS5611-01BA03 data sheet, Sensor Performances table, OSR 4096"
rate_hz: 50.0                  # default sample rate (pressure + temperature conversions at OSR 4096 take ~16.4 ms)
rate_jitter_s: 1.0e-4          # [assumed] 1-sigma host time-stamping jitter (0.1 ms)
noise_pa: 1.2                  # [DS] resolution 0.012 mbar RMS at OSR 4096 -> Pa (1 mbar = 100 Pa)
offset_pa: 0.0                 # fixed offset, Pa
offset_sigma_pa: 150.0         # [DS] accuracy +-1.5 mbar at 25 degC, 750 mbar (used as 1 sigma) -> Pa
lag_s: 8.22e-3                 # [DS] response time 8.22 ms at OSR 4096, used as a first-order lag
quantization_pa: 1.0           # [DS] pressure output resolution 0.01 mbar -> Pa
