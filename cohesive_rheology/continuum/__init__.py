"""Continuum solvers (FiPy) that consume the closures: chute flow and plane shear.

>>> from cohesive_rheology.continuum import solve_chute, solve_plane_shear
"""

from ._common import ConvergenceError, DomainError, NoSteadyStateError  # noqa: F401
from .chute import ChuteResult, solve_chute  # noqa: F401
from .chute_reference import chute_quadrature  # noqa: F401
from .plane_shear import (  # noqa: F401
    PlaneShearResult, band_analysis, equal_area_bands, flow_curve, linear_growth_rate,
    solve_plane_shear, solve_plane_shear_scaled,
)

__all__ = ["solve_chute", "chute_quadrature", "ChuteResult", "ConvergenceError",
           "NoSteadyStateError", "DomainError", "solve_plane_shear", "solve_plane_shear_scaled",
           "PlaneShearResult", "flow_curve", "equal_area_bands", "band_analysis",
           "linear_growth_rate"]
