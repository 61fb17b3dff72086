"""Offline runs, consistency against truth, make-bag draws and the model-free baseline."""
