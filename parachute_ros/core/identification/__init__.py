"""Identification from drop bags: dCN/dalpha, drag, apparent mass and time lag by the prediction-error method, with Fisher-information uncertainty."""
