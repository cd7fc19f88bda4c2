r"""Well-posedness of the local law for continuum solvers.

A continuum solver imposes the pressure and meets the closures along a flow curve
tau(gdot) at fixed p and Bo* (phi follows from the pressure, Eq. 10). Two diagnostics tell whether
the local law can be used as it is:

* the flow-curve slope d tau / d gamma_hat at fixed p and Bo*: where it is negative the law is
  non-monotone, a homogeneous shear state is unstable and the solution bands (a gradient term or
  a regularisation is needed to pick the band width);
* the well-posedness criterion of the incompressible mu(I) rheology of Barker, Schaeffer,
  Bohorquez & Gray, J. Fluid Mech. 779, 794-818 (2015). With mu(I) the friction coefficient
  (here the stress ratio eta at fixed p, so that I = gamma_hat / sqrt(p) varies with the rate
  alone) and nu = d ln mu / d ln I = I mu'(I) / mu, their linear stability analysis of the 2-D
  incompressible equations at high wavenumber finds growth rates that are unbounded in the
  wavenumber (Hadamard ill-posedness) exactly when

  .. math:: 4 \nu^2 - 4 \nu + \mu^2 \left(1 - \frac{\nu}{2}\right)^2 > 0.

  The left side is the discriminant returned here. At nu = 0 (Coulomb friction, the static
  limit) it is mu^2 > 0: ill-posed, as Barker et al. find for the rate-independent law; a
  negative slope gives nu < 0 and is always ill-posed. The criterion ignores compressibility
  (our phi varies with the rate at fixed p), which Barker et al. (2017) show can regularise the
  law, so it is a conservative diagnostic for the compressible model.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ..parameters import ParameterSet
from .derivatives import _stress_and_derivatives
from .domain import check_params, out, state_inputs
from .equations import _cohesion_coefficient, eta_hard_slope, eta_soft_slope, rate_factor
from .static import _static

__all__ = ["WellPosedness", "well_posedness", "barker_discriminant"]


class WellPosedness(NamedTuple):
    """Per-point diagnostics of :func:`well_posedness` (floats for scalar input)."""

    eta: np.ndarray | float            #: stress ratio, the mu of the mu(I) law
    nu: np.ndarray | float             #: d ln eta / d ln I at fixed p and Bo*
    slope: np.ndarray | float          #: d tau / d gamma_hat at fixed p and Bo* (scaled units)
    discriminant: np.ndarray | float   #: 4 nu^2 - 4 nu + eta^2 (1 - nu/2)^2 (Barker et al. 2015)
    ill_posed: np.ndarray | bool       #: discriminant > 0


def barker_discriminant(mu: ArrayLike, nu: ArrayLike) -> np.ndarray:
    r"""Barker et al. (2015) discriminant of the incompressible mu(I) law: ill-posed where > 0.

    .. math:: C = 4 \nu^2 - 4 \nu + \mu^2 (1 - \nu / 2)^2, \qquad \nu = I \mu'(I) / \mu

    (J. Fluid Mech. 779, 794-818, 2015). +inf where nu is infinite.

    Examples
    --------
    >>> float(barker_discriminant(0.4, 0.0))       # Coulomb friction: ill-posed
    0.16000000000000003
    >>> float(barker_discriminant(0.4, 0.1)) < 0   # a rate-dependent friction can be well posed
    True
    """
    mu = np.asarray(mu, dtype=np.float64)
    nu = np.asarray(nu, dtype=np.float64)
    with np.errstate(invalid="ignore", over="ignore"):
        c = 4.0 * nu * nu - 4.0 * nu + mu * mu * (1.0 - 0.5 * nu) ** 2
    return np.where(np.isinf(nu), np.inf, c)


def _fixed_pressure_rate_derivative(phi, g, b, params: ParameterSet):
    """(eta, p, d eta / d gamma_hat at fixed p and Bo*) for gamma_hat > 0.

    With I = gamma_hat / sqrt(p) and phi = phi(p, gamma_hat), the only phi dependence of eta at
    fixed p is through K(phi): ``d eta/dg at p = eta_hard'(I)/sqrt(p) - eta_soft'(g)
    + K Bo* W'(g)/p + (Bo* W K'(phi)/p) dphi/dg``, with ``dphi/dg at p = -p_g / p_phi``.
    """
    eta, _, _, _, _, _, p, p_phi, p_g = _stress_and_derivatives(phi, g, b, params)
    phi, g, b = np.broadcast_arrays(phi, g, b)
    eta_s, a1, i0, b1, a2, g0, b2 = params.require(
        "eta_s", "alpha_1", "I_0", "beta_1", "alpha_2", "gamma_hat_0", "beta_2")
    sp = np.sqrt(p)
    de = eta_hard_slope(g / sp, a1, i0, b1) / sp - eta_soft_slope(g, a2, g0, b2)
    if np.any(b > 0.0):
        (a4,) = params.require("alpha_4")
        k, dk = _cohesion_coefficient(phi, params)
        c = a4 * np.sqrt(b)
        w = rate_factor(g, b, a4)
        dw = np.where(c > 0, -c / (g + c) ** 2, 0.0)
        dphi_dg = np.where((p_g == 0.0) | np.isinf(p_phi), 0.0, -p_g / p_phi)
        e2 = b * w * dk / p
        de = de + k * b * dw / p + np.where(e2 == 0.0, 0.0, e2 * dphi_dg)
    return eta, p, de


def well_posedness(phi: ArrayLike, gamma_hat: ArrayLike, bond: ArrayLike, params: ParameterSet,
                   *, check: bool = True) -> WellPosedness:
    r"""Flow-curve slope, nu = d ln eta / d ln I and Barker et al.'s criterion at each state.

    At fixed pressure p and Bo* the closures give a local friction law eta(I) with
    I = gamma_hat / sqrt(p): phi follows from p (Eq. 10), eta from Eqs. (13)-(15) and (19), (25)
    or (26). This function returns, per point,

    * ``slope`` = d tau / d gamma_hat at fixed p and Bo* (= p d eta / d gamma_hat): negative
      means the flow curve falls, the local law bands and needs a gradient term;
    * ``nu`` = d ln eta / d ln I at fixed p and Bo* (= gamma_hat/eta d eta/d gamma_hat);
    * ``discriminant`` = 4 nu^2 - 4 nu + eta^2 (1 - nu/2)^2, the well-posedness criterion of the
      incompressible mu(I) rheology of Barker, Schaeffer, Bohorquez & Gray, J. Fluid Mech. 779,
      794-818 (2015), with mu = eta: the equations are ill-posed where it is positive;
    * ``ill_posed`` = discriminant > 0 (always so where the slope is negative).

    Parameters
    ----------
    phi, gamma_hat, bond : array_like
        State, as for :func:`~cohesive_rheology.stress_ratio` (gamma_hat = 0 gives the limit
        gamma_hat -> 0+ at fixed phi: nu = I0 eta_hard'(I0) / eta0, ill-posed as Coulomb
        friction is).
    params : ParameterSet
        Model constants.
    check : bool, default True
        Validate the inputs.

    Returns
    -------
    WellPosedness
        Named tuple (eta, nu, slope, discriminant, ill_posed).

    Examples
    --------
    >>> import cohesive_rheology as cr
    >>> ps = cr.parameter_set("hertz-vdw", mu=0.1)
    >>> w = cr.well_posedness(0.58, 1e-2, 0.0, ps)    # inertial regime: eta rises with I
    >>> w.slope > 0, bool(w.ill_posed)
    (True, False)
    >>> bool(cr.well_posedness(0.63, 1e-7, 0.0, ps).ill_posed)   # quasistatic: nearly Coulomb
    True
    """
    check_params(params)
    phi, g, b, scalar = state_inputs(phi, gamma_hat, bond, check=check)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        eta, p, de = _fixed_pressure_rate_derivative(phi, g, b, params)
        phi, g, b = np.broadcast_arrays(phi, g, b)
        eta = np.array(eta, dtype=np.float64)
        nu = np.array(g * de / eta, dtype=np.float64)
        slope = np.array(p * de, dtype=np.float64)
        rest = g == 0.0
        if np.any(rest):
            st = _static(phi[rest], b[rest], params)
            eta_s, a1, i0, b1 = params.require("eta_s", "alpha_1", "I_0", "beta_1")
            (a2, g0, b2) = params.require("alpha_2", "gamma_hat_0", "beta_2")
            i_rest = np.asarray(st.inertial)
            dh0 = np.where(i_rest > 0.0, eta_hard_slope(i_rest, a1, i0, b1), 0.0)
            eta[rest] = st.eta
            nu[rest] = np.where(np.isinf(st.eta), 0.0, i_rest * dh0 / st.eta)
            slope[rest] = _rest_slope(phi[rest], b[rest], st, params)
        disc = barker_discriminant(eta, nu)
    return WellPosedness(out(eta, scalar), out(nu, scalar), out(slope, scalar),
                         out(disc, scalar), bool(disc > 0.0) if scalar else disc > 0.0)


def _rest_slope(phi, b, st, params: ParameterSet):
    """Limit gamma_hat -> 0+ of d tau/d gamma_hat at fixed p, Bo* (0 where the packing carries
    no load at rest without cohesion)."""
    a1, i0, b1, a2, g0, b2 = params.require("alpha_1", "I_0", "beta_1", "alpha_2",
                                            "gamma_hat_0", "beta_2")
    p0 = np.asarray(st.p)
    loaded = p0 > 0.0
    dh0 = eta_hard_slope(0.0, a1, i0, b1)
    dsoft0 = eta_soft_slope(0.0, a2, g0, b2)
    slope = np.where(loaded, np.sqrt(np.where(loaded, p0, 0.0)) * dh0 - p0 * dsoft0, 0.0)
    if np.any(b > 0.0):
        (a4,) = params.require("alpha_4")
        k, dk = _cohesion_coefficient(phi, params)
        coh = b > 0.0
        kb_dw = np.where(coh, -k * b / (a4 * np.sqrt(np.where(coh, b, 1.0))), 0.0)
        p_g, p_phi = np.asarray(st.dp_dgamma), np.asarray(st.dp_dphi)
        # phi fixed at phi_c with eps < 1: p_phi = inf, dphi/dg|_p -> 0
        ratio = np.where((p_g == 0.0) | np.isinf(p_phi), 0.0, p_g / p_phi)
        dkb = np.where(coh, dk * b, 0.0)
        slope = slope + kb_dw - np.where(dkb == 0.0, 0.0, dkb * ratio)
    return slope
