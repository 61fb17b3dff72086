"""Identification from drop bags: dCN/dalpha, drag, apparent mass and time lag by the
prediction-error method, with standard errors from the Fisher information."""
