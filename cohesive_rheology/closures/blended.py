r"""The blended public closures: pressure, stress ratio, shear stress and inertial number.

Each composes the per-equation functions of :mod:`.equations` through the blend of Eq. (10)
(:func:`.regimes.blend`), or evaluates the same composition fused (:mod:`.fused`) when the
parameter set is complete. At gamma_hat = 0 the rate-dependent outputs are the static limit
(:mod:`.static`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..parameters import ParameterSet
from . import fused
from .domain import check_params, out, state_inputs
from .equations import _stress_ratio_from
from .regimes import _pressure_terms, blend
from .static import _static

__all__ = ["pressure", "pressure_noncohesive", "stress_ratio", "shear_stress",
           "inertial_number"]


def _rate_dependent(phi, gamma_hat, bond, params: ParameterSet, check: bool, mode: int,
                    rest_field: str, of_state):
    """A rate-dependent output: fused, or ``of_state(phi, g, bond, p)`` on the reference path;
    the static limit's ``rest_field`` at rest."""
    check_params(params)
    fast = fused.evaluate(phi, gamma_hat, bond, params, mode, check)
    if fast is not None:
        return fast
    phi, g, b, scalar = state_inputs(phi, gamma_hat, bond, check=check)
    p = blend(_pressure_terms(phi, g, b, params))
    phi, g, b = np.broadcast_arrays(phi, g, b)
    with np.errstate(divide="ignore", invalid="ignore"):
        values = of_state(phi, g, b, p)
    rest = g == 0.0
    if np.any(rest):
        values = np.array(values, dtype=np.float64)
        values[rest] = getattr(_static(phi[rest], b[rest], params), rest_field)
    return out(values, scalar)


def pressure(phi: ArrayLike, gamma_hat: ArrayLike, bond: ArrayLike, params: ParameterSet, *,
             check: bool = True):
    r"""Blended pressure of cohesive granular flow, Eq. (10) (Eq. 6 at Bo* = 0).

    The blend (:func:`~cohesive_rheology.blend`) of the terms of Eqs. (7)-(9), (11), (12)
    (Hookean) or (20)-(24) (Hertz): additive above phi_c, harmonic below.

    Parameters
    ----------
    phi : array_like
        Volume fraction, 0 < phi < pi/sqrt(18) (data: 0.50 <= phi <= 0.64).
    gamma_hat : array_like
        Scaled shear rate, 0 <= gamma_hat <= 100 (data: 3.2e-6 to ~0.3). At gamma_hat = 0 it is
        the static limit: p_QS + p_coh,2 above phi_c, the harmonic blend of p_coh,1 and p_coh,2
        below it (0 without cohesion).
    bond : array_like
        Modified Bond number, 0 <= Bo* <= 1 (data: up to 5e-5); 0 is the noncohesive model.
    params : ParameterSet
        Model constants, e.g. ``parameter_set("hertz-vdw", mu=0.1)``.
    check : bool, default True
        Validate the inputs (ValueError naming the bad input). ``False`` skips it.

    Returns
    -------
    float or ndarray
        Scaled pressure p d/k (Hookean) or p/k (Hertz); continuous across phi_c.

    Raises
    ------
    ValueError
        Input outside its valid range, or NaN.
    TypeError
        A bool, string or None as an input, or params not a ParameterSet.
    MissingParameterError
        The set lacks a constant these inputs need (e.g. ``alpha_inert`` below phi_c).

    Examples
    --------
    >>> import cohesive_rheology as cr
    >>> ps = cr.parameter_set("hertz-vdw", mu=0.1)
    >>> round(cr.pressure(0.62, 1e-4, 0.0, ps), 7)
    7.5e-05
    """
    check_params(params)
    fast = fused.evaluate(phi, gamma_hat, bond, params, fused.MODE_PRESSURE, check)
    if fast is not None:
        return fast
    phi, g, b, scalar = state_inputs(phi, gamma_hat, bond, check=check, all_rates=True)
    return out(blend(_pressure_terms(phi, g, b, params)), scalar)


def pressure_noncohesive(phi: ArrayLike, gamma_hat: ArrayLike, params: ParameterSet, *,
                         check: bool = True):
    r"""Blended pressure of noncohesive particles, Eq. (6): Eq. (10) at Bo* = 0.

    .. math::

        \hat p = \begin{cases} \hat p_{QS} + \hat p_{int} & \phi \ge \phi_c \\
        (\hat p_{inert}^{-1} + \hat p_{int}^{-1})^{-1} & \phi < \phi_c \end{cases}

    Examples
    --------
    >>> import cohesive_rheology as cr
    >>> ps = cr.parameter_set("hertz-vdw", mu=0.1)
    >>> cr.pressure_noncohesive(0.62, 1e-4, ps) == cr.pressure(0.62, 1e-4, 0.0, ps)
    True
    """
    return pressure(phi, gamma_hat, 0.0, params, check=check)


def stress_ratio(phi: ArrayLike, gamma_hat: ArrayLike, bond: ArrayLike, params: ParameterSet, *,
                 check: bool = True):
    r"""Shear-stress ratio eta = tau / p across all four regimes.

    Eqs. (13)-(15) for eta*, with the inertial number I = gamma_hat / sqrt(p_hat) from the blended
    pressure (Eq. 10), plus the cohesive correction of Eq. (19) (Hookean, vdW), Eq. (25)
    (Hertz, vdW) or Eq. (26) (Rognon cohesion), chosen by ``params.cohesion``.

    Parameters
    ----------
    phi : array_like
        Volume fraction, 0 < phi < pi/sqrt(18) (data: 0.50 <= phi <= 0.64).
    gamma_hat : array_like
        Scaled shear rate: 0 (at rest) or 1e-100 <= gamma_hat <= 100. At 0 it is the static
        limit of :func:`~cohesive_rheology.static_limit` (eta_s + K Bo*/p0 where the packing
        carries load at rest, eta_hard of the Bagnold inertial number below phi_c without
        cohesion).
    bond : array_like
        Modified Bond number, 0 <= Bo* <= 1.
    params : ParameterSet
        Model constants.
    check : bool, default True
        Validate inputs.

    Returns
    -------
    float or ndarray
        Stress ratio (dimensionless).

    Examples
    --------
    >>> import cohesive_rheology as cr
    >>> ps = cr.parameter_set("hertz-vdw", mu=0.1)
    >>> round(cr.stress_ratio(0.62, 1e-4, 0.0, ps), 4)
    0.2772
    >>> round(cr.stress_ratio(0.62, 0.0, 0.0, ps), 4)   # at rest: the yield stress ratio
    0.268
    """
    return _rate_dependent(phi, gamma_hat, bond, params, check, fused.MODE_ETA, "eta",
                           lambda phi, g, b, p: _stress_ratio_from(phi, g, b, p, params))


def shear_stress(phi: ArrayLike, gamma_hat: ArrayLike, bond: ArrayLike, params: ParameterSet, *,
                 check: bool = True):
    r"""Scaled shear stress tau = eta p (tau d/k Hookean, tau/k Hertz); see :func:`stress_ratio`.

    At rest it is the static limit tau0 = eta_hard(I0) p0 + K(phi) Bo*, finite everywhere.

    Examples
    --------
    >>> import cohesive_rheology as cr
    >>> ps = cr.parameter_set("hertz-vdw", mu=0.1)
    >>> tau = cr.shear_stress(0.58, 1e-3, 1e-5, ps)
    >>> abs(tau / (cr.stress_ratio(0.58, 1e-3, 1e-5, ps) * cr.pressure(0.58, 1e-3, 1e-5, ps))
    ...     - 1) < 1e-12
    True
    """
    return _rate_dependent(phi, gamma_hat, bond, params, check, fused.MODE_TAU, "tau",
                           lambda phi, g, b, p: _stress_ratio_from(phi, g, b, p, params) * p)


def inertial_number(phi: ArrayLike, gamma_hat: ArrayLike, bond: ArrayLike, params: ParameterSet,
                    *, check: bool = True):
    r"""Inertial number I = gdot d / sqrt(p / rho_s) = gamma_hat / sqrt(p_hat) (Sec. V).

    The pressure is the blended model of Eq. (10). I is independent of the stiffness scaling:
    for Hertz p_hat = p/k and gamma_hat = gdot d sqrt(rho_s/k), so the ratio is the same. At rest
    it is 0, or the Bagnold value ``|phi_c - phi|^(chi/2) / sqrt(alpha_inert)`` below phi_c without
    cohesion (the limit gamma_hat -> 0 of the inertial regime).

    Examples
    --------
    >>> import cohesive_rheology as cr
    >>> ps = cr.parameter_set("hertz-vdw", mu=0.1)
    >>> i = cr.inertial_number(0.58, 1e-3, 1e-5, ps)
    >>> abs(i - 1e-3 / cr.pressure(0.58, 1e-3, 1e-5, ps) ** 0.5) < 1e-15
    True
    """
    return _rate_dependent(phi, gamma_hat, bond, params, check, fused.MODE_INERTIAL, "inertial",
                           lambda phi, g, b, p: g / np.sqrt(p))
