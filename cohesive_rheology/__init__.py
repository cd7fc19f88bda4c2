"""cohesive_rheology: closures, reference DEM, calibration and continuum solvers for dense
cohesive granular flow, after Gu, Chialvo & Sundaresan, Phys. Rev. E 90, 032206 (2014).

>>> import cohesive_rheology as cr
>>> ps = cr.parameter_set("hertz-vdw", mu=0.1)
>>> p = cr.pressure(0.60, 1e-3, 5e-5, ps)         # scaled pressure p/k (Hertz)
>>> eta = cr.stress_ratio(0.60, 1e-3, 5e-5, ps)   # tau / p
"""

from .closures import (  # noqa: F401
    PHI_DATA_RANGE, PHI_MAX, PressureDerivatives, PressureShares, PressureTerms, Regime,
    StaticLimit, StressDerivatives, WellPosedness, blend, cohesion_rumpf_corrected,
    eta_cohesive, eta_cohesive_rate_independent, eta_cohesive_rognon, eta_hard,
    eta_mohr_coulomb, eta_noncohesive, eta_soft, inertial_number, p_cohesive_1, p_cohesive_2,
    p_inertial, p_intermediate, p_quasistatic, pressure, pressure_derivatives,
    pressure_noncohesive, pressure_shares, pressure_terms, regime, shear_stress, static_limit,
    stress_derivatives, stress_ratio, volume_fraction, well_posedness,
)
from .parameters import (  # noqa: F401
    PARAMETER_SETS, MissingParameterError, ParameterSet, parameter_set,
)
from . import units  # noqa: F401
from .export import get_include  # noqa: F401

__version__ = "0.1.0"
