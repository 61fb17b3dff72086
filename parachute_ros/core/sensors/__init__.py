"""Sensor samples as the core sees them and the sensor error models (profiles)."""
