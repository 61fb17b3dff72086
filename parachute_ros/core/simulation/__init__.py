"""Time-domain simulation of the descent, parametric studies and their post-processing."""
