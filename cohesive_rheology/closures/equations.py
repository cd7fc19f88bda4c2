r"""One function per equation of Gu, Chialvo & Sundaresan (2014): the regime terms of the pressure
and the stress-ratio model.

The scaled forms of the Hookean equations (7)-(12) and of their Hertz counterparts (20)-(24) are
identical, so one function serves both. The terms take plain arrays and floats (state first,
constants after), so that lmfit can wrap them directly; they do not validate.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..parameters import ParameterSet

__all__ = [
    "p_quasistatic", "intermediate_exponent", "cohesive_exponent", "p_intermediate",
    "p_inertial", "p_cohesive_1", "p_cohesive_2",
    "eta_hard", "eta_soft", "eta_noncohesive", "eta_mohr_coulomb", "cohesion_rumpf_corrected",
    "eta_cohesive_rate_independent", "eta_cohesive", "eta_cohesive_rognon",
]


# ---------------------------------------------------------------------------------------------
# pressure terms
# ---------------------------------------------------------------------------------------------

def p_quasistatic(phi: ArrayLike, phi_c: float, eps: float, alpha_qs: float) -> np.ndarray:
    r"""Quasistatic pressure, Eq. (7) (Hookean, p d/k) and Eq. (20) (Hertz, p/k).

    .. math:: \hat p_{QS} = \alpha_{QS} |\phi - \phi_c|^{\epsilon}

    Parameters
    ----------
    phi : array_like
        Volume fraction (used for phi >= phi_c in the blend, Eq. 10).
    phi_c, eps, alpha_qs : float
        Critical volume fraction, exponent epsilon and prefactor (Table I).

    Returns
    -------
    ndarray
        Scaled pressure.

    Examples
    --------
    >>> round(float(p_quasistatic(0.62, 0.587, 0.67, 0.20)), 6)
    0.020344
    """
    return alpha_qs * np.abs(np.asarray(phi, dtype=np.float64) - phi_c) ** eps


def intermediate_exponent(eps: float, chi: float) -> float:
    r"""Exponent of the intermediate regime, m_int = 2 eps / (eps + chi) (Sec. IV, Eq. 8).

    Examples
    --------
    >>> round(intermediate_exponent(1.0, 2.08), 4)
    0.6494
    """
    return 2.0 * eps / (eps + chi)


def cohesive_exponent(eps: float, chi: float) -> float:
    r"""Exponent of the cohesive intermediate term, eps / (eps + chi) (Eq. 12).

    Examples
    --------
    >>> round(cohesive_exponent(1.0, 2.08), 4)
    0.3247
    """
    return eps / (eps + chi)


def p_intermediate(gamma_hat: ArrayLike, eps: float, chi: float, alpha_int: float) -> np.ndarray:
    r"""Intermediate-regime pressure, Eq. (8) (Hookean) and Eq. (21) (Hertz).

    .. math:: \hat p_{int} = \alpha_{int} \hat\gamma^{2\epsilon/(\epsilon+\chi)}

    Parameters
    ----------
    gamma_hat : array_like
        Scaled shear rate, >= 0.
    eps, chi, alpha_int : float
        Exponents of Eqs. (7) and (9) and the prefactor (Table I).

    Examples
    --------
    >>> round(float(p_intermediate(1e-3, 1.0, 2.08, 0.15)), 6)
    0.001691
    """
    return alpha_int * np.asarray(gamma_hat, dtype=np.float64) ** intermediate_exponent(eps, chi)


def p_inertial(phi: ArrayLike, gamma_hat: ArrayLike, phi_c: float, chi: float,
               alpha_inert: float) -> np.ndarray:
    r"""Inertial (Bagnold) pressure, Eq. (9) (Hookean) and Eq. (22) (Hertz).

    .. math:: \hat p_{inert} = \frac{\alpha_{inert} \hat\gamma^2}{|\phi_c - \phi|^{\chi}}

    Used for phi < phi_c; infinite at phi = phi_c (NaN there at gamma_hat = 0, a 0/0 that the
    blend of Eq. (10) resolves to the limit). In dimensional form
    ``p = alpha_inert rho_s d^2 gdot^2 / |phi_c - phi|^chi``, independent of the stiffness.

    Examples
    --------
    >>> float(p_inertial(0.55, 1e-3, 0.614, 1.43, 0.13)) > 0
    True
    """
    phi = np.asarray(phi, dtype=np.float64)
    g = np.asarray(gamma_hat, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        return alpha_inert * g * g / np.abs(phi_c - phi) ** chi


def p_cohesive_1(phi: ArrayLike, bond: ArrayLike, phi_c: float, phi_a: float,
                 alpha_coh1: float) -> np.ndarray:
    r"""Cohesive pressure below phi_c, Eq. (11) (Hookean) and Eq. (23) (Hertz).

    .. math:: \hat p_{coh,1} = \alpha_{coh,1} Bo^* \frac{|\phi - \phi_a|}{|\phi_c - \phi|}

    Rate independent; vanishes at phi = phi_a and diverges at phi_c. Fitted for
    0.50 <= phi < phi_c (Fig. 9).

    Examples
    --------
    >>> round(float(p_cohesive_1(0.55, 5e-5, 0.614, 0.45, 0.15)), 8)
    1.172e-05
    """
    phi = np.asarray(phi, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        return alpha_coh1 * np.asarray(bond, dtype=np.float64) * np.abs(phi - phi_a) / np.abs(
            phi_c - phi)


def p_cohesive_2(bond: ArrayLike, eps: float, chi: float, alpha_coh2: float) -> np.ndarray:
    r"""Cohesive correction of the intermediate branch, Eq. (12) (Hookean) and Eq. (24) (Hertz).

    .. math:: \hat p_{coh,2} = \alpha_{coh,2} (Bo^*)^{\epsilon/(\epsilon+\chi)}

    Examples
    --------
    >>> round(float(p_cohesive_2(5e-5, 1.56, 1.43, 0.006)), 7)
    3.42e-05
    """
    return alpha_coh2 * np.asarray(bond, dtype=np.float64) ** cohesive_exponent(eps, chi)


# ---------------------------------------------------------------------------------------------
# stress ratio
# ---------------------------------------------------------------------------------------------

def eta_hard(inertial: ArrayLike, eta_s: float, alpha_1: float, I_0: float,
             beta_1: float) -> np.ndarray:
    r"""Hard-particle stress ratio, Eq. (14).

    .. math:: \eta_{hard}(I) = \eta_s + \frac{\alpha_1}{(I_0/I)^{\beta_1} + 1}

    Written as alpha_1 I^beta_1 / (I_0^beta_1 + I^beta_1), which is the same and finite at I = 0.

    Examples
    --------
    >>> round(float(eta_hard(0.32, 0.268, 0.37, 0.32, 1.5)), 4)   # I = I_0: eta_s + alpha_1/2
    0.453
    """
    x = np.asarray(inertial, dtype=np.float64) ** beta_1
    return eta_s + alpha_1 * x / (I_0 ** beta_1 + x)


def eta_hard_slope(inertial: ArrayLike, alpha_1: float, I_0: float, beta_1: float) -> np.ndarray:
    r"""d eta_hard / d I of Eq. (14).

    alpha_1 beta_1 I^(beta_1-1) I_0^beta_1 / (I_0^beta_1 + I^beta_1)^2.

    At I = 0 it is 0 (beta_1 > 1), alpha_1 / I_0 (beta_1 = 1) or inf (beta_1 < 1).

    Examples
    --------
    >>> float(eta_hard_slope(0.0, 0.27, 0.32, 1.0)) == 0.27 / 0.32
    True
    """
    inertial = np.asarray(inertial, dtype=np.float64)
    c1 = I_0 ** beta_1
    x = inertial ** beta_1
    with np.errstate(divide="ignore"):
        return alpha_1 * beta_1 * inertial ** (beta_1 - 1.0) * c1 / (c1 + x) ** 2


def eta_soft(gamma_hat: ArrayLike, alpha_2: float, gamma_hat_0: float,
             beta_2: float) -> np.ndarray:
    r"""Softness correction of the stress ratio, Eq. (15).

    .. math:: \eta_{soft}(\hat\gamma) = \frac{\alpha_2}{(\hat\gamma_0/\hat\gamma)^{\beta_2} + 1}

    Examples
    --------
    >>> round(float(eta_soft(0.1, 0.2, 0.1, 1.0)), 15)   # gamma_hat = gamma_hat_0: alpha_2 / 2
    0.1
    """
    x = np.asarray(gamma_hat, dtype=np.float64) ** beta_2
    return alpha_2 * x / (gamma_hat_0 ** beta_2 + x)


def eta_soft_slope(gamma_hat: ArrayLike, alpha_2: float, gamma_hat_0: float,
                   beta_2: float) -> np.ndarray:
    r"""d eta_soft / d gamma_hat of Eq. (15) (at 0: alpha_2 / gamma_hat_0 when beta_2 = 1).

    Examples
    --------
    >>> round(float(eta_soft_slope(0.0, 0.2, 0.1, 1.0)), 12)
    2.0
    """
    g = np.asarray(gamma_hat, dtype=np.float64)
    c2 = gamma_hat_0 ** beta_2
    with np.errstate(divide="ignore"):
        return alpha_2 * beta_2 * g ** (beta_2 - 1.0) * c2 / (c2 + g ** beta_2) ** 2


def eta_noncohesive(inertial: ArrayLike, gamma_hat: ArrayLike, params: ParameterSet) -> np.ndarray:
    r"""Stress ratio of noncohesive particles, Eq. (13): eta* = eta_hard(I) - eta_soft(gamma_hat).

    Examples
    --------
    >>> import cohesive_rheology as cr
    >>> round(float(eta_noncohesive(0.0, 0.0, cr.parameter_set("hertz-vdw", mu=0.1))), 3)
    0.268
    """
    eta_s, a1, i0, b1, a2, g0, b2 = params.require(
        "eta_s", "alpha_1", "I_0", "beta_1", "alpha_2", "gamma_hat_0", "beta_2")
    return eta_hard(inertial, eta_s, a1, i0, b1) - eta_soft(gamma_hat, a2, g0, b2)


def eta_mohr_coulomb(eta_star: ArrayLike, cohesion: ArrayLike, p: ArrayLike) -> np.ndarray:
    r"""Mohr-Coulomb stress ratio, Eq. (16): eta = eta* + C / p (C and p in the same scale).

    Examples
    --------
    >>> float(eta_mohr_coulomb(0.3, 2e-5, 1e-4))
    0.5
    """
    return np.asarray(eta_star, dtype=np.float64) + np.asarray(cohesion, dtype=np.float64) / p


def cohesion_rumpf_corrected(z: ArrayLike, eta_star: ArrayLike, phi: ArrayLike, bond: ArrayLike,
                             *, a: float = 1.0, b: float = 1.0, z_n: float = 3.0) -> np.ndarray:
    r"""Rumpf cohesion corrected for nonaffine displacements, Eq. (17), scaled by k/d.

    .. math:: C^{corr}_{Rumpf} d/k = a (Z - Z_n)^b \eta^* \phi Bo^* / \pi

    The paper's fit (Fig. 13) uses a = b = 1, Z_n = 3.

    Examples
    --------
    >>> float(cohesion_rumpf_corrected(3.0, 0.3, 0.58, 5e-5))   # Z = Z_n: no cohesion
    0.0
    """
    return a * np.asarray(np.asarray(z, dtype=np.float64) - z_n) ** b * eta_star * phi * bond / np.pi


def eta_cohesive_rate_independent(eta_star: ArrayLike, phi: ArrayLike, bond: ArrayLike,
                                  p: ArrayLike, alpha_3: float) -> np.ndarray:
    r"""Stress ratio in the rate-independent regimes, Eq. (18).

    .. math:: \eta = \eta^* + \frac{\alpha_3 \phi Bo^*}{\hat p}

    Examples
    --------
    >>> round(float(eta_cohesive_rate_independent(0.3, 0.58, 5e-5, 1e-4, 0.23)), 6)
    0.3667
    """
    return np.asarray(eta_star, dtype=np.float64) + alpha_3 * phi * bond / p


def rate_factor(gamma_hat: ArrayLike, bond: ArrayLike, alpha_4: float) -> np.ndarray:
    r"""Rate factor of Eqs. (19), (25), (26): 1 / (gamma_hat / (alpha_4 sqrt(Bo*)) + 1).

    Written as c / (gamma_hat + c) with c = alpha_4 sqrt(Bo*), and 0 (not NaN) at Bo* = 0.

    Examples
    --------
    >>> float(rate_factor(1e-3, 1e-4, 0.1))    # gamma_hat = alpha_4 sqrt(Bo*): one half
    0.5
    """
    c = alpha_4 * np.sqrt(np.asarray(bond, dtype=np.float64))
    with np.errstate(invalid="ignore"):
        w = c / (np.asarray(gamma_hat, dtype=np.float64) + c)
    return np.where(c > 0.0, w, 0.0)


def eta_cohesive(eta_star: ArrayLike, phi: ArrayLike, gamma_hat: ArrayLike, bond: ArrayLike,
                 p: ArrayLike, alpha_3: float, alpha_4: float) -> np.ndarray:
    r"""Cohesive stress ratio across all regimes, Eq. (19) (Hookean) and Eq. (25) (Hertz).

    .. math::
        \eta = \eta^* + \frac{\alpha_3 \phi Bo^*}{\hat p}
               \frac{1}{\hat\gamma / (\alpha_4 \sqrt{Bo^*}) + 1}

    Eq. (25) prints gdot where Eq. (19) has gamma_hat; it is read as gamma_hat (scaled units).

    Examples
    --------
    >>> round(float(eta_cohesive(0.3, 0.58, 0.0, 5e-5, 1e-4, 0.23, 0.1)), 6)   # at rest: Eq. (18)
    0.3667
    """
    w = rate_factor(gamma_hat, bond, alpha_4)
    return np.asarray(eta_star, dtype=np.float64) + alpha_3 * phi * bond / p * w


def eta_cohesive_rognon(eta_star: ArrayLike, phi: ArrayLike, gamma_hat: ArrayLike,
                        bond: ArrayLike, p: ArrayLike, alpha_5: float, phi_a: float,
                        alpha_4: float) -> np.ndarray:
    r"""Stress ratio for Rognon cohesion, Eq. (26).

    .. math::
        \eta = \eta^* + \frac{\alpha_5 (\phi - \phi_a) \phi Bo^*}{\hat p}
               \frac{1}{\hat\gamma / (\alpha_4 \sqrt{Bo^*}) + 1}

    Valid for phi > phi_a (= 0.50); the correction is negative below phi_a.

    Examples
    --------
    >>> float(eta_cohesive_rognon(0.3, 0.50, 1e-3, 5e-5, 1e-4, 10.3, 0.50, 0.5))  # at phi_a
    0.3
    """
    w = rate_factor(gamma_hat, bond, alpha_4)
    return np.asarray(eta_star, dtype=np.float64) + alpha_5 * (phi - phi_a) * phi * bond / p * w


# ---------------------------------------------------------------------------------------------
# composition of the stress-ratio equations (used by the blended functions)
# ---------------------------------------------------------------------------------------------

def _cohesion_coefficient(phi, params: ParameterSet):
    """K(phi), dK/dphi with eta = eta* + K(phi) Bo* W / p: alpha_3 phi (vdW, Eqs. 19, 25) or
    alpha_5 (phi - phi_a) phi (Rognon, Eq. 26)."""
    if params.cohesion == "rognon":
        a5, phi_a = params.require("alpha_5", "phi_a")
        return a5 * (phi - phi_a) * phi, a5 * (2.0 * phi - phi_a)
    (a3,) = params.require("alpha_3")
    return a3 * phi, a3 * np.ones_like(phi)


def _stress_ratio_from(phi, g, b, p, params: ParameterSet):
    """eta of Eqs. (13)-(15) with (19)/(25)/(26) at a given blended pressure p (gamma_hat > 0)."""
    inert = g / np.sqrt(p)
    eta_star = eta_noncohesive(inert, g, params)
    if not np.any(b > 0.0):
        return np.broadcast_to(eta_star, np.broadcast(phi, g, b).shape) + 0.0
    (a4,) = params.require("alpha_4")
    if params.cohesion == "rognon":
        a5, phi_a = params.require("alpha_5", "phi_a")
        return eta_cohesive_rognon(eta_star, phi, g, b, p, a5, phi_a, a4)
    (a3,) = params.require("alpha_3")
    return eta_cohesive(eta_star, phi, g, b, p, a3, a4)
