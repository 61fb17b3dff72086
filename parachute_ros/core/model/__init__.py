"""The canopy-store model: system, coefficient tables, apparent mass, atmosphere, equations, kernel."""
