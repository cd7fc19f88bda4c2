r"""The closures as numba scalar functions, for a user's own ``@numba.njit`` loops.

The numpy API (:func:`cohesive_rheology.pressure` and the other functions of
:mod:`cohesive_rheology.closures`) is the reference and the validating entry point; the functions
here compute the same equations on one state point at a time, with the parameters packed into a
float64 vector by :func:`pack`, and can be called from inside compiled code (no Python objects,
``cache=True``). ``tests/test_kernels_equivalence.py`` checks them against the numpy closures (and
the C header and Fortran module against both) to 1e-12 relative.

**They do not validate their inputs.** Out-of-range or NaN inputs give NaN, inf or meaningless
numbers instead of a ValueError; validate with the numpy API (or your own bounds) outside the
loop. The valid domain is the numpy API's: 0 < phi < 0.74, gamma_hat = 0 or 1e-100 <= gamma_hat
<= 100, 0 <= bond <= 1. At gamma_hat = 0 (a cell at rest) every function returns the static limit
of :func:`cohesive_rheology.static_limit` (:func:`static_limit` here), the limit gamma_hat -> 0+.

Parameter vector
----------------
``pack(ps)`` returns a float64 array of length :data:`N_PARAMS` with the constants at the indices
below (the same order as the fields of ``cr_params`` in ``cohesive_rheology.h``, so the array can
be passed to C or Fortran as a ``cr_params *``):

====  ======================  ==========================================================
idx   name                    meaning
====  ======================  ==========================================================
0-18  ``PHI_C`` ... ``ALPHA_5``  the model constants, in the order of
                              :data:`cohesive_rheology.parameters.MODEL_CONSTANTS`; a
                              constant that is not part of the model (``alpha_3`` of a
                              Rognon set, ``alpha_5`` of a vdW set) is 0
19    ``CONTACT``             0 Hookean (p d/k), 1 Hertz (p/k): units only, the scaled
                              equations are the same
20    ``COHESION``            0 van der Waals (Eqs. 19, 25), 1 Rognon (Eq. 26)
21    ``M_INT``               2 eps / (eps + chi), exponent of Eq. (8)
22    ``M_COH``               eps / (eps + chi), exponent of Eq. (12)
23    ``I0_POW_BETA_1``       I_0 ** beta_1 (Eq. 14)
24    ``GAMMA0_POW_BETA_2``   gamma_hat_0 ** beta_2 (Eq. 15)
25    ``LAYOUT``              :data:`LAYOUT_VERSION` of this layout
====  ======================  ==========================================================

Entries 21-24 are derived from the constants (computed once by :func:`pack`).

Examples
--------
>>> import numba
>>> import cohesive_rheology as cr
>>> from cohesive_rheology import jit
>>> P = jit.pack(cr.parameter_set("hertz-vdw", mu=0.1))
>>> @numba.njit
... def mean_pressure(phi, gamma_hat, bond, P):
...     s = 0.0
...     for i in range(phi.size):
...         s += jit.pressure(phi[i], gamma_hat[i], bond[i], P)
...     return s / phi.size
>>> import numpy as np
>>> phi = np.array([0.58, 0.62]); g = np.array([1e-3, 1e-4]); b = np.zeros(2)
>>> bool(np.isclose(mean_pressure(phi, g, b, P), cr.pressure(phi, g, b, cr.parameter_set(
...     "hertz-vdw", mu=0.1)).mean(), rtol=1e-12))
True
"""

from __future__ import annotations

import math

import numba

from .kernel_layout import (  # noqa: F401  (re-exported: the layout of the vector)
    ALPHA_1, ALPHA_2, ALPHA_3, ALPHA_4, ALPHA_5, ALPHA_COH1, ALPHA_COH2, ALPHA_INERT, ALPHA_INT,
    ALPHA_QS, BETA_1, BETA_2, CHI, COHESION, COHESION_ROGNON, COHESION_VDW, CONTACT,
    CONTACT_HERTZ, CONTACT_HOOKEAN, EPS, ETA_S, FIELDS, GAMMA0_POW_BETA_2, GAMMA_HAT_0,
    I0_POW_BETA_1, I_0, LAYOUT, LAYOUT_VERSION, M_COH, M_INT, N_PARAMS, PHI_A, PHI_C, pack,
)

__all__ = [
    "pack", "pressure", "stress_ratio", "shear_stress", "pressure_stress_ratio",
    "pressure_derivatives", "stress_derivatives", "volume_fraction", "static_limit",
    "N_PARAMS", "LAYOUT_VERSION", "FIELDS",
    "PHI_C", "CHI", "EPS", "ALPHA_QS", "ALPHA_INT", "ALPHA_INERT", "PHI_A", "ALPHA_COH1",
    "ALPHA_COH2", "ETA_S", "I_0", "ALPHA_1", "BETA_1", "GAMMA_HAT_0", "ALPHA_2", "BETA_2",
    "ALPHA_3", "ALPHA_4", "ALPHA_5", "CONTACT", "COHESION", "M_INT", "M_COH", "I0_POW_BETA_1",
    "GAMMA0_POW_BETA_2", "LAYOUT", "CONTACT_HOOKEAN", "CONTACT_HERTZ", "COHESION_VDW",
    "COHESION_ROGNON",
]

_jit = numba.njit(cache=True, error_model="numpy", nogil=True)
# the helpers, and the public functions where other functions of this module call them, are
# inlined at numba IR level: an ordinary call passing the parameter array costs a reference
# count and ~10 arguments per call, as much as the arithmetic
_inline = numba.njit(cache=True, error_model="numpy", nogil=True, inline="always")


@_inline
def _pow(x, a):
    """x ** a for x >= 0 (0 ** a = 0 for a > 0), with the exponents of the paper's sets exact."""
    if a == 1.0:
        return x
    if a == 2.0:
        return x * x
    if a == 1.5:
        return x * math.sqrt(x)
    return math.exp(a * math.log(x))


@_inline
def _branch_b(gamma_hat, bond, P):
    """p_int + p_coh,2 (Eqs. 8, 12) and its gamma_hat derivative."""
    bb = P[ALPHA_INT] * math.exp(P[M_INT] * math.log(gamma_hat))
    if bond > 0.0:
        bb += P[ALPHA_COH2] * math.exp(P[M_COH] * math.log(bond))
    return bb


def pressure(phi, gamma_hat, bond, P):
    """Blended pressure, Eq. (10) (Eq. 6 at Bo* = 0); p d/k Hookean, p/k Hertz.

    Same as :func:`cohesive_rheology.pressure` on one point, without input validation.
    ``gamma_hat = 0`` gives the static limit (p_QS + p_coh,2 above phi_c, the cohesive term
    below).

    Examples
    --------
    >>> import cohesive_rheology as cr
    >>> from cohesive_rheology import jit
    >>> ps = cr.parameter_set("hertz-vdw", mu=0.1)
    >>> round(jit.pressure(0.62, 1e-4, 0.0, jit.pack(ps)), 7)
    7.5e-05
    """
    bb = _branch_b(gamma_hat, bond, P)
    d = phi - P[PHI_C]
    if d >= 0.0:
        return P[ALPHA_QS] * _pow(d, P[EPS]) + bb
    s = -d
    a = P[ALPHA_INERT] * gamma_hat * gamma_hat * math.exp(-P[CHI] * math.log(s))
    if bond > 0.0:
        a += P[ALPHA_COH1] * bond * abs(phi - P[PHI_A]) / s
    den = a + bb
    if den > 0.0:
        return a / den * bb
    return 0.0


_pressure_inline = _inline(pressure)
pressure = _jit(pressure)


@_inline
def _cohesion_k(phi, P):
    """K(phi), dK/dphi of eta = eta* + K Bo* W / p: alpha_3 phi (vdW), alpha_5 (phi - phi_a) phi."""
    if P[COHESION] == COHESION_ROGNON:
        return P[ALPHA_5] * (phi - P[PHI_A]) * phi, P[ALPHA_5] * (2.0 * phi - P[PHI_A])
    return P[ALPHA_3] * phi, P[ALPHA_3]


@_inline
def _eta_from_p(phi, gamma_hat, bond, p, P):
    """Eqs. (13)-(15) with I = gamma_hat / sqrt(p), plus Eq. (19)/(25) or (26)."""
    x = _pow(gamma_hat / math.sqrt(p), P[BETA_1])
    eta = P[ALPHA_1] * (x / (x + P[I0_POW_BETA_1])) + P[ETA_S]
    y = _pow(gamma_hat, P[BETA_2])
    eta -= P[ALPHA_2] * (y / (y + P[GAMMA0_POW_BETA_2]))
    if bond > 0.0:
        c = P[ALPHA_4] * math.sqrt(bond)
        k, _ = _cohesion_k(phi, P)
        eta += k * bond / p * (c / (gamma_hat + c))
    return eta


# ---------------------------------------------------------------------------------------------
# the static limit (gamma_hat = 0): cells at rest
# ---------------------------------------------------------------------------------------------

@_inline
def _at_zero(coef, expo):
    """lim_{g -> 0+} coef g^expo."""
    if expo > 0.0:
        return 0.0
    if expo == 0.0:
        return coef
    if coef == 0.0:
        return 0.0
    return math.inf if coef > 0.0 else -math.inf


@_inline
def _signed_inf(x):
    if x == 0.0:
        return 0.0
    return math.inf if x > 0.0 else -math.inf


@_inline
def _static_pressure(phi, bond, P):
    """p, dp/dphi, dp/dgamma_hat at gamma_hat = 0 (limits gamma_hat -> 0+)."""
    phi_c = P[PHI_C]
    eps = P[EPS]
    m = P[M_INT]
    dbb0 = _at_zero(P[ALPHA_INT] * m, m - 1.0)    # d p_int / d gamma_hat at 0
    bb = 0.0
    if bond > 0.0:
        bb = P[ALPHA_COH2] * math.exp(P[M_COH] * math.log(bond))
    if phi >= phi_c:
        s = phi - phi_c
        p = P[ALPHA_QS] * _pow(s, eps) + bb
        if s > 0.0:
            dphi = P[ALPHA_QS] * eps * math.exp((eps - 1.0) * math.log(s))
        elif eps < 1.0:
            dphi = math.inf
        elif eps == 1.0:
            dphi = P[ALPHA_QS]
        else:
            dphi = 0.0
        return p, dphi, dbb0
    s = phi_c - phi
    a = 0.0
    da_dphi = 0.0
    if bond > 0.0:
        dist = phi - P[PHI_A]
        cb = P[ALPHA_COH1] * bond
        sign = 1.0 if dist > 0.0 else (-1.0 if dist < 0.0 else 0.0)
        a = cb * abs(dist) / s
        da_dphi = cb * sign / s + a / s
    den = a + bb
    if den > 0.0:
        r = a / den
        q = bb / den
    else:
        r = 0.0
        q = 0.0
    dg = 0.0
    if r > 0.0:
        dg = math.inf if math.isinf(dbb0) else r * r * dbb0
    return bb * r, q * q * da_dphi, dg


def static_limit(phi, bond, P):
    """The closures at rest (gamma_hat = 0) and their derivatives, the limits gamma_hat -> 0+.

    Returns ``(p, dp_dphi, dp_dgamma, eta, deta_dphi, deta_dgamma, tau, dtau_dphi,
    dtau_dgamma)``, as :func:`cohesive_rheology.static_limit` on one point (see that function
    for the formulas: eta0 = eta_s + K Bo*/p0 where the packing carries load at rest,
    eta_hard(I_B) below phi_c without cohesion); the functions of this module return these
    values at ``gamma_hat == 0``. No validation.

    Examples
    --------
    >>> import cohesive_rheology as cr
    >>> from cohesive_rheology import jit
    >>> P = jit.pack(cr.parameter_set("hertz-vdw", mu=0.1))
    >>> round(jit.static_limit(0.63, 0.0, P)[3], 3)     # the yield stress ratio eta_s
    0.268
    """
    p0, p_phi, p_g = _static_pressure(phi, bond, P)
    phi_c = P[PHI_C]
    chi = P[CHI]
    m = P[M_INT]
    a1 = P[ALPHA_1]
    b1 = P[BETA_1]
    c1 = P[I0_POW_BETA_1]
    a_int = P[ALPHA_INT]
    below = phi < phi_c
    loaded = p0 > 0.0
    inert_held = below and not loaded          # p0 = 0 below phi_c: I -> I_B
    at_phi_c = (not below) and not loaded      # phi = phi_c, Bo* = 0: p = p_int -> 0
    s = phi_c - phi if below else 1.0
    i_rest = 0.0
    if inert_held:
        i_rest = math.exp(0.5 * chi * math.log(s)) / math.sqrt(P[ALPHA_INERT])
    x = _pow(i_rest, b1)
    h0 = P[ETA_S] + a1 * x / (c1 + x)
    if i_rest > 0.0:
        dh0 = a1 * b1 * _pow(i_rest, b1 - 1.0) * c1 / ((c1 + x) * (c1 + x))
    else:
        dh0 = _at_zero(a1 * b1 / c1, b1 - 1.0)
    dsoft0 = _at_zero(P[ALPHA_2] * P[BETA_2] / P[GAMMA0_POW_BETA_2], P[BETA_2] - 1.0)
    coh = bond > 0.0
    kb = 0.0
    dkb = 0.0
    dw0 = 0.0
    k = 0.0
    dk = 0.0
    if coh:
        k, dk = _cohesion_k(phi, P)
        kb = k * bond
        dkb = dk * bond
        dw0 = -1.0 / (P[ALPHA_4] * math.sqrt(bond))
    # values
    coh_eta = 0.0 if kb == 0.0 else kb / p0
    eta = h0 + coh_eta
    tau = h0 * p0 + kb
    # d/d phi
    hard_phi = dh0 * (-0.5 * chi) * i_rest / s if inert_held else 0.0
    if at_phi_c:
        if math.isinf(p_phi):
            hard_phi = -math.inf
        elif p_phi == 0.0:
            hard_phi = 0.0
        else:
            coef = -0.5 * a1 * b1 / c1 * math.pow(a_int, -0.5 * b1 - 1.0) * p_phi
            hard_phi = _at_zero(coef, (1.0 - 0.5 * m) * b1 - m)
    coh_phi = 0.0
    if coh and loaded:
        coh_phi = (dkb - (0.0 if kb == 0.0 else kb * p_phi) / p0) / p0
    elif coh:
        coh_phi = _signed_inf(dk - k * chi / s)
    deta_dphi = hard_phi + coh_phi
    # d/d gamma_hat
    hard_g = dh0 / math.sqrt(p0) if loaded else 0.0
    if inert_held and not coh:
        hard_g = dh0 * _at_zero((2.0 - m) / (2.0 * a_int * (i_rest if i_rest > 0.0 else 1.0)),
                                1.0 - m)
    coef_c = a1 * b1 / c1 * (1.0 - 0.5 * m) * math.pow(a_int, -0.5 * b1)
    expo_c = (1.0 - 0.5 * m) * b1 - 1.0
    if at_phi_c:
        hard_g = _at_zero(coef_c, expo_c)
    coh_g = 0.0
    if coh and loaded:
        coh_g = 0.0 if kb == 0.0 else kb * (dw0 - p_g / p0) / p0
    elif coh:
        coh_g = -_signed_inf(kb)
    deta_dg = hard_g - dsoft0 + coh_g
    # tau = eta* p + K Bo* W, differentiated in that grouping (no inf - inf)
    i_dh = i_rest * dh0 if i_rest > 0.0 else 0.0
    dtau_dphi = (0.0 if p_phi == 0.0 else p_phi * (h0 - 0.5 * i_dh)) + dkb
    tau_g_hard = math.sqrt(p0) * dh0 if loaded else 0.0
    if at_phi_c:
        tau_g_hard = _at_zero(a_int * coef_c, expo_c + m)
    dtau_dg = (tau_g_hard + (0.0 if p_g == 0.0 else p_g * h0) - p0 * dsoft0
               + (0.0 if kb == 0.0 else kb * dw0))
    return p0, p_phi, p_g, eta, deta_dphi, deta_dg, tau, dtau_dphi, dtau_dg


_static_limit_inline = _inline(static_limit)
static_limit = _jit(static_limit)


@_jit
def stress_ratio(phi, gamma_hat, bond, P):
    """Stress ratio eta = tau / p (Eqs. 13-15 with Eq. 19, 25 or 26); at rest the static limit.

    Same as :func:`cohesive_rheology.stress_ratio` on one point, without input validation.

    Examples
    --------
    >>> import cohesive_rheology as cr
    >>> from cohesive_rheology import jit
    >>> ps = cr.parameter_set("hertz-vdw", mu=0.1)
    >>> round(jit.stress_ratio(0.62, 1e-4, 0.0, jit.pack(ps)), 4)
    0.2772
    """
    if gamma_hat == 0.0:
        return _static_limit_inline(phi, bond, P)[3]
    p = _pressure_inline(phi, gamma_hat, bond, P)
    return _eta_from_p(phi, gamma_hat, bond, p, P)


@_jit
def shear_stress(phi, gamma_hat, bond, P):
    """Scaled shear stress tau = eta p (tau d/k Hookean, tau/k Hertz); at rest the static limit.

    Examples
    --------
    >>> import cohesive_rheology as cr
    >>> from cohesive_rheology import jit
    >>> ps = cr.parameter_set("hertz-vdw", mu=0.1)
    >>> tau = jit.shear_stress(0.62, 1e-4, 0.0, jit.pack(ps))
    >>> bool(abs(tau / cr.shear_stress(0.62, 1e-4, 0.0, ps) - 1.0) < 1e-12)
    True
    """
    if gamma_hat == 0.0:
        return _static_limit_inline(phi, bond, P)[6]
    p = _pressure_inline(phi, gamma_hat, bond, P)
    return _eta_from_p(phi, gamma_hat, bond, p, P) * p


@_jit
def pressure_stress_ratio(phi, gamma_hat, bond, P):
    """Pressure and stress ratio of one point in one call: ``(p, eta)``.

    What a cell update usually needs; cheaper than :func:`pressure` and :func:`stress_ratio`
    separately (the pressure is computed once).

    Examples
    --------
    >>> import cohesive_rheology as cr
    >>> from cohesive_rheology import jit
    >>> p, eta = jit.pressure_stress_ratio(0.62, 1e-4, 0.0, jit.pack(cr.parameter_set(
    ...     "hertz-vdw", mu=0.1)))
    >>> round(p, 7), round(eta, 4)
    (7.5e-05, 0.2772)
    """
    if gamma_hat == 0.0:
        st = _static_limit_inline(phi, bond, P)
        return st[0], st[3]
    p = _pressure_inline(phi, gamma_hat, bond, P)
    return p, _eta_from_p(phi, gamma_hat, bond, p, P)


def pressure_derivatives(phi, gamma_hat, bond, P):
    """Pressure (Eq. 10) and its derivatives: ``(p, dp_dphi, dp_dgamma)``.

    Same as :func:`cohesive_rheology.pressure_derivatives` on one point (at phi == phi_c the
    quasistatic-side derivative, +inf when eps < 1; at gamma_hat = 0 the one-sided limits of
    :func:`static_limit`), without input validation.

    Examples
    --------
    >>> import cohesive_rheology as cr
    >>> from cohesive_rheology import jit
    >>> ps = cr.parameter_set("hookean-vdw", mu=0.1)
    >>> p, dp_dphi, dp_dg = jit.pressure_derivatives(0.63, 1e-3, 0.0, jit.pack(ps))
    >>> round(dp_dphi, 6)   # alpha_QS eps (phi - phi_c)^(eps - 1) with eps = 1
    0.36
    """
    if gamma_hat == 0.0:
        return _static_pressure(phi, bond, P)
    phi_c = P[PHI_C]
    eps = P[EPS]
    m = P[M_INT]
    lg = math.log(gamma_hat)
    pint = P[ALPHA_INT] * math.exp(m * lg)
    bb = pint
    if bond > 0.0:
        bb += P[ALPHA_COH2] * math.exp(P[M_COH] * math.log(bond))
    dbb_dg = P[ALPHA_INT] * m * math.exp((m - 1.0) * lg)
    if phi >= phi_c:
        s = phi - phi_c
        p = P[ALPHA_QS] * _pow(s, eps) + bb
        if s > 0.0:
            dphi = P[ALPHA_QS] * eps * math.exp((eps - 1.0) * math.log(s))
        elif eps < 1.0:
            dphi = math.inf
        elif eps == 1.0:
            dphi = P[ALPHA_QS]
        else:
            dphi = 0.0
        return p, dphi, dbb_dg
    s = phi_c - phi
    sc = math.exp(P[CHI] * math.log(s))
    a = P[ALPHA_INERT] * gamma_hat * gamma_hat / sc
    da_dphi = a * P[CHI] / s
    da_dg = 2.0 * P[ALPHA_INERT] * gamma_hat / sc
    if bond > 0.0:
        dist = phi - P[PHI_A]
        cb = P[ALPHA_COH1] * bond
        sign = 1.0 if dist > 0.0 else (-1.0 if dist < 0.0 else 0.0)
        a += cb * abs(dist) / s
        da_dphi += cb * sign / s + cb * abs(dist) / (s * s)
    den = a + bb
    if den > 0.0:
        r = a / den
        q = bb / den
    else:
        r = 0.0
        q = 0.0
    return bb * r, q * q * da_dphi, q * q * da_dg + r * r * dbb_dg


_pressure_derivatives_inline = _inline(pressure_derivatives)
pressure_derivatives = _jit(pressure_derivatives)


@_jit
def stress_derivatives(phi, gamma_hat, bond, P):
    """eta and tau = eta p with their derivatives (at gamma_hat = 0 those of :func:`static_limit`).

    Returns ``(eta, deta_dphi, deta_dgamma, tau, dtau_dphi, dtau_dgamma)``, as
    :func:`cohesive_rheology.stress_derivatives` on one point, without input validation.

    Examples
    --------
    >>> import cohesive_rheology as cr
    >>> from cohesive_rheology import jit
    >>> ps = cr.parameter_set("hookean-vdw", mu=0.1)
    >>> out = jit.stress_derivatives(0.60, 1e-3, 1e-5, jit.pack(ps))
    >>> ref = cr.stress_derivatives(0.60, 1e-3, 1e-5, ps)
    >>> max(abs(a / b - 1.0) for a, b in zip(out, ref)) < 1e-12
    True
    """
    if gamma_hat == 0.0:
        st = _static_limit_inline(phi, bond, P)
        return st[3], st[4], st[5], st[6], st[7], st[8]
    p, p_phi, p_g = _pressure_derivatives_inline(phi, gamma_hat, bond, P)
    b1 = P[BETA_1]
    b2 = P[BETA_2]
    sp = math.sqrt(p)
    inert = gamma_hat / sp
    di_dphi = -0.5 * inert / p * p_phi
    di_dg = 1.0 / sp - 0.5 * inert / p * p_g
    xi = _pow(inert, b1)
    c1 = P[I0_POW_BETA_1]
    h = P[ETA_S] + P[ALPHA_1] * xi / (c1 + xi)
    dh_di = P[ALPHA_1] * b1 * _pow(inert, b1 - 1.0) * c1 / ((c1 + xi) * (c1 + xi))
    xg = _pow(gamma_hat, b2)
    c2 = P[GAMMA0_POW_BETA_2]
    soft = P[ALPHA_2] * xg / (c2 + xg)
    dsoft_dg = P[ALPHA_2] * b2 * _pow(gamma_hat, b2 - 1.0) * c2 / ((c2 + xg) * (c2 + xg))
    eta = h - soft
    deta_dphi = dh_di * di_dphi
    deta_dg = dh_di * di_dg - dsoft_dg
    if bond > 0.0:
        k, dk = _cohesion_k(phi, P)
        c = P[ALPHA_4] * math.sqrt(bond)
        w = c / (gamma_hat + c)
        dw = -c / ((gamma_hat + c) * (gamma_hat + c))
        eta += k * bond * w / p
        deta_dphi += bond * w * ((dk - k * (p_phi / p)) / p)
        deta_dg += k * bond * ((dw - w * (p_g / p)) / p)
    tau = eta * p
    return (eta, deta_dphi, deta_dg, tau, deta_dphi * p + eta * p_phi,
            deta_dg * p + eta * p_g)


@_inline
def _log_a_residual(u, log_target, g2a, cb, smax, chi):
    """log a(s) - log a_target and its u-derivative at s = exp(u) (Eqs. 9 + 11 below phi_c)."""
    s = math.exp(u)
    t1 = g2a * math.exp(-chi * u)
    t2 = cb * (smax - s) / s
    a = t1 + t2
    return math.log(a) - log_target, (-chi * t1 - cb * smax / s) / a


@_jit
def volume_fraction(p_hat, gamma_hat, bond, P):
    """Volume fraction at which the blended pressure (Eq. 10) equals ``p_hat``.

    The inverse of :func:`pressure` in phi on its monotone branch (phi > phi_a when Bo* > 0), as
    :func:`cohesive_rheology.volume_fraction`: closed form above phi_c and for Bo* = 0, a
    safeguarded Newton iteration in log(phi_c - phi) for cohesive points below phi_c. Returns NaN
    where the monotone branch does not reach ``p_hat`` (the numpy function raises there); no
    other validation.

    Examples
    --------
    >>> import cohesive_rheology as cr
    >>> from cohesive_rheology import jit
    >>> P = jit.pack(cr.parameter_set("hookean-vdw", mu=0.1))
    >>> p = jit.pressure(0.58, 1e-3, 2e-5, P)
    >>> round(jit.volume_fraction(p, 1e-3, 2e-5, P), 12)
    0.58
    """
    phi_c = P[PHI_C]
    bb = _branch_b(gamma_hat, bond, P)
    if p_hat >= bb:
        return phi_c + math.exp(math.log(max(p_hat - bb, 0.0) / P[ALPHA_QS]) / P[EPS])
    a_target = p_hat * bb / (bb - p_hat)
    g2a = P[ALPHA_INERT] * gamma_hat * gamma_hat
    if not bond > 0.0:
        return phi_c - math.exp(math.log(g2a / a_target) / P[CHI])
    smax = phi_c - P[PHI_A]
    cb = P[ALPHA_COH1] * bond
    if g2a == 0.0:    # at rest: a(s) = cb (smax - s) / s = a_target
        return phi_c - cb * smax / (a_target + cb)
    chi = P[CHI]
    lt = math.log(a_target)
    hi = math.log(smax)
    lo = math.log(smax * 1e-15)
    f_hi, _ = _log_a_residual(hi, lt, g2a, cb, smax, chi)
    if f_hi > 0.0:
        return math.nan
    f_lo, _ = _log_a_residual(lo, lt, g2a, cb, smax, chi)
    if f_lo < 0.0:
        return math.nan
    if f_hi == 0.0:
        return phi_c - smax
    # the residual decreases in u = log s; start at the root of the dominant term
    u = min(max(-(lt - math.log(g2a)) / chi if g2a > 0.0 else hi, lo), hi)
    for _ in range(200):
        f, df = _log_a_residual(u, lt, g2a, cb, smax, chi)
        if f > 0.0:
            lo = u
        elif f < 0.0:
            hi = u
        else:
            break
        un = u - f / df
        if not (lo < un < hi):
            un = 0.5 * (lo + hi)
        if abs(un - u) <= 1e-15 * abs(u) + 1e-300 or hi - lo <= 4e-16 * abs(u):
            u = un
            break
        u = un
    return phi_c - math.exp(u)
