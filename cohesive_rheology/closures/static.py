r"""The static limit: the closures at gamma_hat = 0 (cells at rest), with their derivatives.

At rest the model is rate independent wherever something other than the rate carries the
pressure. Every value below is the limit gamma_hat -> 0+ at fixed (phi, Bo*), so the closures are
continuous at gamma_hat = 0; every derivative is the limit of the derivative (one-sided in
gamma_hat). Notation: ``s = |phi - phi_c|``, m = 2 eps / (eps + chi) (Eq. 8), W the rate factor of
Eqs. (19)/(25)/(26) with W(0) = 1 and dW/dgamma_hat(0) = -1 / (alpha_4 sqrt(Bo*)), and
K(phi) = alpha_3 phi (van der Waals, Eqs. 19 and 25) or alpha_5 (phi - phi_a) phi (Rognon, Eq. 26).

Pressure (Eq. 10 at gamma_hat = 0)
    phi >= phi_c: p0 = p_QS + p_coh,2 (Eqs. 7, 12); below phi_c: the harmonic blend of p_coh,1 and
    p_coh,2 (Eqs. 11, 12), which is 0 without cohesion (a noncohesive packing below phi_c carries
    no load at rest) and at phi = phi_a. d p0/d gamma_hat is that of p_int at 0 times its weight in
    the blend: +inf where m < 1 (the Hookean sets), alpha_int (m = 1), 0 (m > 1, Hertz mu = 0.1),
    and 0 where p0 = 0.

Stress ratio (Eqs. 13-15 with 18/19, 25 or 26)
    Where p0 > 0 the inertial number I = gamma_hat / sqrt(p) tends to 0, eta_soft to 0 and W to 1:

    .. math:: \eta_0 = \eta_s + K(\phi) Bo^* / \hat p_0,

    which is Eq. (18) for the van der Waals sets (``hookean-vdw`` with alpha_3 of Table I,
    ``hertz-vdw``) and eta_s + alpha_5 (phi - phi_a) phi Bo* / p0 for ``hookean-rognon``; at
    Bo* = 0 above phi_c it is the yield stress ratio eta_s of every set. Where p0 = 0 below phi_c
    the packing is held by inertia alone as gamma_hat -> 0: p -> p_inert, and I tends to the
    rate-independent Bagnold value I_B = s^(chi/2) / sqrt(alpha_inert), so

    .. math:: \eta_0 = \eta_{hard}(I_B) \quad (Bo^* = 0,\ \phi < \phi_c).

    At phi = phi_a with Bo* > 0 (p0 = 0, finite cohesion) the van der Waals eta0 is +inf (tau0 is
    finite) and the Rognon one eta_hard(I_B) (its K vanishes there). The limit is not continuous
    in Bo* at 0 below phi_c: at any Bo* > 0 cohesion carries the load at rest and
    ``eta0 -> eta_s + K s / (alpha_coh,1 |phi - phi_a|)`` as Bo* -> 0+.

Shear stress
    tau0 = eta_hard(I0) p0 + K Bo* (finite everywhere, also where eta0 is infinite).

The d/d gamma_hat limits follow from the leading powers of gamma_hat: for p0 > 0,
d eta/d gamma_hat -> eta_hard'(0) / sqrt(p0) - eta_soft'(0) + K Bo* (W'(0) - p_gamma / p0) / p0,
which is -inf for the van der Waals sets with m < 1 (p grows like gamma_hat^m); for Bo* = 0
below phi_c, I^2 = I_B^2 + gamma_hat^(2-m) / alpha_int gives d I / d gamma_hat -> 0 (m < 1),
1 / (2 alpha_int I_B) (m = 1) or +inf (m > 1).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ..parameters import ParameterSet
from .domain import as_f64, check_bond, check_params, check_range, out, PHI_MAX, PHI_RANGE_TEXT
from .equations import (_cohesion_coefficient, eta_hard, eta_hard_slope, intermediate_exponent)
from .regimes import _pressure_and_derivatives

__all__ = ["StaticLimit", "static_limit"]


class StaticLimit(NamedTuple):
    """The closures at gamma_hat = 0 and their derivatives (scaled units)."""

    p: np.ndarray | float
    dp_dphi: np.ndarray | float
    dp_dgamma: np.ndarray | float
    eta: np.ndarray | float
    deta_dphi: np.ndarray | float
    deta_dgamma: np.ndarray | float
    tau: np.ndarray | float
    dtau_dphi: np.ndarray | float
    dtau_dgamma: np.ndarray | float
    inertial: np.ndarray | float


def _at_zero(coef, expo: float):
    """lim_{g -> 0+} coef g^expo (coef an array, expo a number)."""
    coef = np.asarray(coef, dtype=np.float64)
    if expo > 0.0:
        return np.zeros_like(coef)
    if expo == 0.0:
        return coef
    return np.where(coef == 0.0, 0.0, np.copysign(np.inf, coef))


def _signed_inf(x):
    """+inf, -inf or 0 with the sign of x."""
    return np.where(x == 0.0, 0.0, np.copysign(np.inf, x))


def _static(phi, b, params: ParameterSet) -> StaticLimit:
    """The static limit on float64 arrays (no validation)."""
    phi, b = np.broadcast_arrays(np.asarray(phi, dtype=np.float64),
                                 np.asarray(b, dtype=np.float64))
    zero = np.zeros(phi.shape)
    p0, p_phi, p_g = _pressure_and_derivatives(phi, zero, b, params)
    phi_c, chi, eps, a_int = params.require("phi_c", "chi", "eps", "alpha_int")
    eta_s, a1, i0, b1, a2, g0, b2 = params.require(
        "eta_s", "alpha_1", "I_0", "beta_1", "alpha_2", "gamma_hat_0", "beta_2")
    m = intermediate_exponent(eps, chi)
    below = phi < phi_c
    unloaded = ~(p0 > 0.0)
    inert_held = below & unloaded            # p0 = 0 below phi_c: I -> I_B
    at_phi_c = ~below & unloaded             # phi = phi_c, Bo* = 0: p = p_int -> 0
    s = np.where(below, phi_c - phi, 1.0)
    i_rest = zero
    if np.any(inert_held):
        (a_inert,) = params.require("alpha_inert")
        i_rest = np.where(inert_held, s ** (0.5 * chi) / np.sqrt(a_inert), 0.0)
    h0 = eta_hard(i_rest, eta_s, a1, i0, b1)
    with np.errstate(divide="ignore", invalid="ignore"):
        dh0 = np.where(i_rest > 0.0, eta_hard_slope(i_rest, a1, i0, b1),
                       _at_zero(a1 * b1 / i0 ** b1, b1 - 1.0))
    dsoft0 = float(_at_zero(a2 * b2 / g0 ** b2, b2 - 1.0))
    coh = b > 0.0
    kb = dkb = dw0 = zero
    if np.any(coh):
        (a4,) = params.require("alpha_4")
        k, dk = _cohesion_coefficient(phi, params)
        kb = np.where(coh, k * b, 0.0)
        dkb = np.where(coh, dk * b, 0.0)
        with np.errstate(divide="ignore"):
            dw0 = np.where(coh, -1.0 / (a4 * np.sqrt(b)), 0.0)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        loaded = ~unloaded
        # values
        coh_eta = np.where(kb == 0.0, 0.0, kb / p0)             # +-inf where p0 = 0
        eta = h0 + coh_eta
        tau = h0 * p0 + kb
        # d/d phi of the hard-particle part: dI/dphi = -(chi/2) I_B / s where held by inertia;
        # at phi_c (Bo* = 0) the leading power of -0.5 eta_hard'(I) I p_phi / p
        hard_phi = np.where(inert_held, dh0 * (-0.5 * chi) * i_rest / s, 0.0)
        if np.any(at_phi_c):
            coef = -0.5 * a1 * b1 / i0 ** b1 * a_int ** (-0.5 * b1 - 1.0) * p_phi
            lim = _at_zero(coef, (1.0 - 0.5 * m) * b1 - m)
            lim = np.where(np.isinf(p_phi), -np.inf, np.where(p_phi == 0.0, 0.0, lim))
            hard_phi = np.where(at_phi_c, lim, hard_phi)
        coh_phi = np.where(coh & loaded, (dkb - np.where(kb == 0.0, 0.0, kb * p_phi) / p0) / p0,
                           0.0)
        if np.any(coh & unloaded):
            # phi = phi_a: p -> p_inert q, p_phi / p -> chi / s, so b (dK - K chi / s) / p
            k, dk = _cohesion_coefficient(phi, params)
            coh_phi = np.where(coh & unloaded, _signed_inf(dk - k * chi / s), coh_phi)
        deta_dphi = hard_phi + coh_phi
        # d/d gamma_hat
        hard_g = np.where(loaded, dh0 / np.sqrt(np.where(loaded, p0, 1.0)), 0.0)
        hard_g_bagnold = dh0 * _at_zero((2.0 - m) / (2.0 * a_int * np.where(
            i_rest > 0.0, i_rest, 1.0)), 1.0 - m)
        hard_g = np.where(inert_held & ~coh, hard_g_bagnold, hard_g)
        coef_c = a1 * b1 / i0 ** b1 * (1.0 - 0.5 * m) * a_int ** (-0.5 * b1)
        expo_c = (1.0 - 0.5 * m) * b1 - 1.0
        hard_g = np.where(at_phi_c, _at_zero(coef_c, expo_c), hard_g)
        coh_g = np.where(coh & loaded, np.where(kb == 0.0, 0.0, kb * (dw0 - p_g / p0) / p0), 0.0)
        coh_g = np.where(coh & unloaded, -_signed_inf(kb), coh_g)
        deta_dg = hard_g - dsoft0 + coh_g
        # shear stress tau = eta* p + K Bo* W, differentiated in that grouping (no inf - inf)
        i_dh = np.where(i_rest > 0.0, i_rest * dh0, 0.0)
        dtau_dphi = np.where(p_phi == 0.0, 0.0, p_phi * (h0 - 0.5 * i_dh)) + dkb
        tau_g_hard = np.where(loaded, np.sqrt(np.where(loaded, p0, 0.0)) * dh0, 0.0)
        tau_g_hard = np.where(at_phi_c, _at_zero(a_int * coef_c, expo_c + m), tau_g_hard)
        dtau_dg = (tau_g_hard + np.where(p_g == 0.0, 0.0, p_g * h0) - p0 * dsoft0
                   + np.where(kb == 0.0, 0.0, kb * dw0))
    return StaticLimit(p0, p_phi, p_g, eta, deta_dphi, deta_dg, tau, dtau_dphi, dtau_dg,
                       i_rest + 0.0)


def static_limit(phi: ArrayLike, bond: ArrayLike, params: ParameterSet, *,
                 check: bool = True) -> StaticLimit:
    r"""The closures of a packing at rest (gamma_hat = 0), with their derivatives.

    The values the public functions return at gamma_hat = 0: ``pressure``, ``stress_ratio``,
    ``shear_stress``, ``inertial_number``, ``pressure_derivatives`` and ``stress_derivatives``.
    Each is the limit gamma_hat -> 0+ at fixed phi and Bo* (see :mod:`.static` for the formulas per
    parameter set): p0 = p_QS + p_coh,2 above phi_c and the harmonic blend of p_coh,1 and p_coh,2
    below it (0 without cohesion); eta0 = eta_s + K(phi) Bo* / p0 where p0 > 0 (Eq. 18 for the
    van der Waals sets) and eta_hard(I_B), ``I_B = |phi_c - phi|^(chi/2) / sqrt(alpha_inert)``,
    below phi_c without cohesion. Derivatives in gamma_hat are one-sided and may be +-inf (they are
    where p grows like gamma_hat^m with m = 2 eps/(eps + chi) < 1); eta0 is +inf at phi = phi_a
    for van der Waals cohesion, where tau0 stays finite. No value is NaN for valid input.

    Parameters
    ----------
    phi : array_like
        Volume fraction, 0 < phi < pi/sqrt(18).
    bond : array_like
        Bo*, 0 <= Bo* <= 1.
    params : ParameterSet
        Model constants.
    check : bool, default True
        Validate the inputs.

    Returns
    -------
    StaticLimit
        Named tuple (p, dp_dphi, dp_dgamma, eta, deta_dphi, deta_dgamma, tau, dtau_dphi,
        dtau_dgamma, inertial); floats for scalar input.

    Examples
    --------
    >>> import cohesive_rheology as cr
    >>> ps = cr.parameter_set("hertz-vdw", mu=0.1)
    >>> st = cr.static_limit(0.63, 0.0, ps)          # above phi_c, noncohesive: the yield ratio
    >>> round(st.eta, 3), st.eta == cr.stress_ratio(0.63, 0.0, 0.0, ps)
    (0.268, True)
    >>> st = cr.static_limit(0.58, 5e-5, ps)         # cohesive, below phi_c: Eq. (18)
    >>> abs(st.eta - (0.268 + ps.alpha_3 * 0.58 * 5e-5 / st.p)) < 1e-12
    True
    """
    check_params(params)
    scalar = np.ndim(phi) == 0 and np.ndim(bond) == 0
    ph = as_f64(phi, "phi")
    b = as_f64(bond, "bond")
    if check:
        with np.errstate(invalid="ignore"):
            check_range("phi", ph, ~((ph > 0.0) & (ph < PHI_MAX)), PHI_RANGE_TEXT)
        check_bond(b)
    st = _static(ph, b, params)
    return StaticLimit(*(out(x, scalar) for x in st))
