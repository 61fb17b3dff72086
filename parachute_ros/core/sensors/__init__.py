"""Sensor samples as the core sees them, the sensor error models (profiles), raw-sample tests."""
