"""cohesive_rheology: closures, reference DEM, calibration and continuum solvers
for dense cohesive granular flow (Gu, Chialvo & Sundaresan, Phys. Rev. E 90, 032206, 2014)."""

__version__ = "0.1.0"
