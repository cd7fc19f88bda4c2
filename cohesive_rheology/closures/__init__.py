r"""Closures of the cohesive dense-flow rheology of Gu, Chialvo & Sundaresan (2014).

All quantities are dimensionless (scaled units d = rho_s = k = 1):

* ``phi``: solid volume fraction;
* ``gamma_hat``: scaled shear rate, gdot d / sqrt(k / (rho_s d)) (Hookean) or gdot d / sqrt(k/rho_s)
  (Hertz);
* ``bond``: the modified Bond number Bo* (Sec. II of the paper): A / (24 k theta^2 d^2) Hookean vdW,
  A / (24 k theta^2 d^3) Hertz vdW, N_A / (k d) Rognon;
* pressures ``p``: p d / k (Hookean) or p / k (Hertz).

Modules
-------
:mod:`.equations`
    One function per paper equation (Eqs. 7-9, 11-19, 25, 26; the Hertz forms 20-24 are the
    same in scaled units).
:mod:`.regimes`
    Eq. (10): the regime terms at a state (:func:`pressure_terms`), their blend (:func:`blend`),
    their shares (:func:`pressure_shares`) and the dominant regime (:func:`regime`).
:mod:`.blended`
    :func:`pressure` (Eq. 10; Eq. 6 at Bo* = 0), :func:`stress_ratio` (Eqs. 13-15 with 19, 25 or
    26), :func:`shear_stress`, :func:`inertial_number`.
:mod:`.derivatives`
    :func:`pressure_derivatives`, :func:`stress_derivatives` (analytic, for Newton solvers).
:mod:`.static`
    :func:`static_limit`: the closures at rest (gamma_hat = 0), which the functions above return
    there.
:mod:`.inverse`
    :func:`volume_fraction`, the inverse of the pressure in phi.
:mod:`.stability`
    :func:`well_posedness`: flow-curve slope, nu = d ln eta / d ln I and the well-posedness
    criterion of Barker et al. (2015) for continuum solvers.
:mod:`.fused`
    The fused, cache-blocked evaluator behind the blended functions (``fused.USE_FAST``).
:mod:`.domain`
    The accepted domain (:data:`PHI_MAX`, :data:`GAMMA_HAT_MIN`, ...) and input validation.

Validity
--------
The paper's DEM data cover 0.50 <= phi <= 0.64, 3.2e-6 <= gamma_hat <= about 0.3 and
0 <= Bo* <= 5e-5 (Hookean). Inputs are *accepted* on the wider, physically meaningful domain
0 < phi < pi/sqrt(18) (the densest sphere packing), gamma_hat = 0 (at rest) or
1e-100 <= gamma_hat <= 100 (every 0 <= gamma_hat <= 100 for the pressure) and 0 <= Bo* <= 1;
anything else, or NaN, raises a ValueError naming the input, how many entries are bad and the
exact bound applied; a bool, string or None raises a TypeError naming the argument. Pass
``check=False`` to skip the range validation in inner loops.

Broadcasting follows numpy ufuncs; scalars in give floats out; any float input (float32 too) is
computed in float64.

Examples
--------
>>> import cohesive_rheology as cr
>>> ps = cr.parameter_set("hookean-rognon", mu=0.1)
>>> round(cr.pressure(0.62, 1e-3, 5e-5, ps), 6)
0.005055
"""

from __future__ import annotations

from .blended import inertial_number, pressure, pressure_noncohesive, shear_stress, stress_ratio
from .derivatives import (PressureDerivatives, StressDerivatives, pressure_derivatives,
                          stress_derivatives)
from .domain import BOND_MAX, GAMMA_HAT_MAX, GAMMA_HAT_MIN, PHI_DATA_RANGE, PHI_MAX
from .equations import (cohesion_rumpf_corrected, cohesive_exponent, eta_cohesive,
                        eta_cohesive_rate_independent, eta_cohesive_rognon, eta_hard,
                        eta_hard_slope, eta_mohr_coulomb, eta_noncohesive, eta_soft,
                        eta_soft_slope, intermediate_exponent, p_cohesive_1, p_cohesive_2,
                        p_inertial, p_intermediate, p_quasistatic, rate_factor)
from .inverse import volume_fraction
from .regimes import (PressureShares, PressureTerms, Regime, blend, pressure_shares,
                      pressure_terms, regime)
from .stability import WellPosedness, well_posedness
from .static import StaticLimit, static_limit

# private names calibration.regime_shares calls (the public forms are
# pressure_terms / pressure_shares)
from .domain import state_inputs as _state_inputs
from .regimes import _pressure_terms  # noqa: F401


def _inputs(phi, gamma_hat, bond, *, check: bool, allow_zero_rate: bool = False):
    """(phi, g, bond, scalar) as :func:`.domain.state_inputs` (``allow_zero_rate``: all rates)."""
    return _state_inputs(phi, gamma_hat, bond, check=check, all_rates=allow_zero_rate)


__all__ = [
    # one function per equation
    "p_quasistatic", "p_intermediate", "p_inertial", "p_cohesive_1", "p_cohesive_2",
    "intermediate_exponent", "cohesive_exponent",
    "eta_hard", "eta_hard_slope", "eta_soft", "eta_soft_slope", "eta_noncohesive",
    "eta_mohr_coulomb", "cohesion_rumpf_corrected", "eta_cohesive_rate_independent",
    "rate_factor", "eta_cohesive", "eta_cohesive_rognon",
    # Eq. (10)
    "PressureTerms", "pressure_terms", "blend", "PressureShares", "pressure_shares", "Regime",
    "regime",
    # blended public functions
    "pressure", "pressure_noncohesive", "stress_ratio", "shear_stress", "inertial_number",
    "pressure_derivatives", "stress_derivatives", "PressureDerivatives", "StressDerivatives",
    "StaticLimit", "static_limit", "volume_fraction", "WellPosedness", "well_posedness",
    "PHI_MAX", "PHI_DATA_RANGE", "GAMMA_HAT_MIN", "GAMMA_HAT_MAX", "BOND_MAX",
]
