r"""Analytic derivatives of the blended closures in phi and gamma_hat, for implicit solvers."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ..parameters import ParameterSet
from .domain import check_params, out, state_inputs
from .equations import (_cohesion_coefficient, eta_hard, eta_hard_slope, eta_soft,
                        eta_soft_slope, intermediate_exponent)
from .regimes import _pressure_and_derivatives
from .static import _static

__all__ = ["PressureDerivatives", "StressDerivatives", "pressure_derivatives",
           "stress_derivatives"]


class PressureDerivatives(NamedTuple):
    """Pressure and its partial derivatives (scaled units)."""

    p: np.ndarray | float
    dp_dphi: np.ndarray | float
    dp_dgamma: np.ndarray | float


class StressDerivatives(NamedTuple):
    """Stress ratio and shear stress with their partial derivatives (scaled units)."""

    eta: np.ndarray | float
    deta_dphi: np.ndarray | float
    deta_dgamma: np.ndarray | float
    tau: np.ndarray | float
    dtau_dphi: np.ndarray | float
    dtau_dgamma: np.ndarray | float


def pressure_derivatives(phi: ArrayLike, gamma_hat: ArrayLike, bond: ArrayLike,
                         params: ParameterSet, *, check: bool = True) -> PressureDerivatives:
    r"""Pressure (Eq. 10) and its analytic derivatives d p/d phi and d p/d gamma_hat.

    For implicit solvers. p is continuous but not differentiable at phi_c: below it
    d p/d phi -> 0 as phi -> phi_c, above it d p/d phi = alpha_QS eps (phi - phi_c)^(eps-1). At
    phi == phi_c exactly the right-hand (quasistatic-side) derivative is returned, which is
    +inf when eps < 1 (mu = 0.3, 0.5 in Table I). At gamma_hat = 0 the derivatives are the
    static limit (:func:`~cohesive_rheology.static_limit`): d p/d gamma_hat is one-sided there and
    +inf where the intermediate term carries weight and m = 2 eps/(eps + chi) < 1.

    Parameters
    ----------
    phi, gamma_hat, bond : array_like
        State: 0 < phi < pi/sqrt(18); gamma_hat = 0 or 1e-100 <= gamma_hat <= 100;
        0 <= Bo* <= 1.
    params : ParameterSet
        Model constants.
    check : bool, default True
        Validate the inputs.

    Returns
    -------
    PressureDerivatives
        Named tuple (p, dp_dphi, dp_dgamma).

    Examples
    --------
    >>> import cohesive_rheology as cr
    >>> ps = cr.parameter_set("hertz-vdw", mu=0.1)
    >>> d = cr.pressure_derivatives(0.62, 1e-4, 0.0, ps)
    >>> abs(d.p / cr.pressure(0.62, 1e-4, 0.0, ps) - 1) < 1e-14, d.dp_dphi > 0, d.dp_dgamma > 0
    (True, True, True)
    """
    check_params(params)
    phi, g, b, scalar = state_inputs(phi, gamma_hat, bond, check=check)
    p, dphi, dg = _pressure_and_derivatives(phi, g, b, params)
    return PressureDerivatives(out(p, scalar), out(dphi, scalar), out(dg, scalar))


def _inertial_rate_derivative(g, inert, p, t, m):
    """d I / d gamma_hat at fixed phi, free of the cancellation in 1/sqrt(p) - I p_g / (2 p).

    I^2 = g^2 / p. Above phi_c, d(I^2)/dg = g (2 p_QS + (2 - m) p_int + 2 p_coh,2) / p^2; below it
    1/p = 1/a + 1/b (Eq. 10) with a = p_inert + p_coh,1 = A g^2 + P1, b = p_int + P2, so
    d(I^2)/dg = 2 g P1 / a^2 + g ((2 - m) p_int + 2 P2) / b^2: every term is positive.
    """
    rate_part = (2.0 - m) * t.intermediate + 2.0 * t.cohesive_2
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        # written as (g / x) (y / x) so that no x^2 underflows
        up = (g / p) * ((2.0 * t.quasistatic + rate_part) / p)
        a = t.inertial + t.cohesive_1
        bb = t.intermediate + t.cohesive_2
        lo = 2.0 * (g / a) * (t.cohesive_1 / a) + (g / bb) * (rate_part / bb)
    return np.where(t.above, up, lo) / (2.0 * inert)


def _stress_and_derivatives(phi, g, b, params: ParameterSet):
    """(eta, deta_dphi, deta_dg, tau, dtau_dphi, dtau_dg, p, p_phi, p_g) for gamma_hat > 0."""
    p, p_phi, p_g, t = _pressure_and_derivatives(phi, g, b, params, terms=True)
    phi, g, b = np.broadcast_arrays(phi, g, b)
    eta_s, a1, i0, b1, a2, g0, b2, eps, chi = params.require(
        "eta_s", "alpha_1", "I_0", "beta_1", "alpha_2", "gamma_hat_0", "beta_2", "eps", "chi")
    inert = g / np.sqrt(p)
    dI_dphi = -0.5 * inert / p * p_phi
    dI_dg = _inertial_rate_derivative(g, inert, p, t, intermediate_exponent(eps, chi))
    h = eta_hard(inert, eta_s, a1, i0, b1)
    dh_dI = eta_hard_slope(inert, a1, i0, b1)
    soft = eta_soft(g, a2, g0, b2)
    dsoft_dg = eta_soft_slope(g, a2, g0, b2)
    eta_star = h - soft
    eta = eta_star
    deta_dphi = dh_dI * dI_dphi
    deta_dg = dh_dI * dI_dg - dsoft_dg
    # tau = eta* p + K Bo* W, differentiated in that grouping (finite where p_phi is infinite)
    dtau_dphi = p_phi * (eta_star - 0.5 * inert * dh_dI)
    dtau_dg = p * dh_dI * dI_dg + p_g * eta_star - p * dsoft_dg
    tau = eta_star * p
    if np.any(b > 0.0):
        (a4,) = params.require("alpha_4")
        K, dK = _cohesion_coefficient(phi, params)
        c = a4 * np.sqrt(b)
        with np.errstate(invalid="ignore"):
            W = np.where(c > 0, c / (g + c), 0.0)
            dW = np.where(c > 0, -c / (g + c) ** 2, 0.0)
        coh = b > 0.0  # only there: a Bo* = 0 point must not pick up 0 * inf at phi_c
        with np.errstate(invalid="ignore"):
            eta = eta + np.where(coh, K * b * W / p, 0.0)
            deta_dphi = deta_dphi + np.where(coh, b * W * ((dK - K * (p_phi / p)) / p), 0.0)
            deta_dg = deta_dg + np.where(coh, K * b * ((dW - W * (p_g / p)) / p), 0.0)
            tau = tau + np.where(coh, K * b * W, 0.0)
            dtau_dphi = dtau_dphi + np.where(coh, b * W * dK, 0.0)
            dtau_dg = dtau_dg + np.where(coh, K * b * dW, 0.0)
    return eta, deta_dphi, deta_dg, tau, dtau_dphi, dtau_dg, p, p_phi, p_g


def stress_derivatives(phi: ArrayLike, gamma_hat: ArrayLike, bond: ArrayLike,
                       params: ParameterSet, *, check: bool = True) -> StressDerivatives:
    r"""Stress ratio eta and shear stress tau = eta p with analytic d/d phi and d/d gamma_hat.

    Differentiates Eqs. (13)-(15) with I = gamma_hat p^(-1/2) and the cohesive term of Eq. (19),
    (25) or (26), using :func:`pressure_derivatives` for p. Same domain as that function; at
    gamma_hat = 0 the static limit of :func:`~cohesive_rheology.static_limit` (one-sided
    d/d gamma_hat, possibly +-inf; never NaN).

    Returns
    -------
    StressDerivatives
        Named tuple (eta, deta_dphi, deta_dgamma, tau, dtau_dphi, dtau_dgamma).

    Examples
    --------
    >>> import cohesive_rheology as cr
    >>> ps = cr.parameter_set("hertz-vdw", mu=0.1)
    >>> s = cr.stress_derivatives(0.58, 1e-3, 1e-5, ps)
    >>> s.eta == cr.stress_ratio(0.58, 1e-3, 1e-5, ps)
    True
    """
    check_params(params)
    phi, g, b, scalar = state_inputs(phi, gamma_hat, bond, check=check)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        res = _stress_and_derivatives(phi, g, b, params)[:6]
    phi, g, b = np.broadcast_arrays(phi, g, b)
    rest = g == 0.0
    if np.any(rest):
        st = _static(phi[rest], b[rest], params)
        rest_values = (st.eta, st.deta_dphi, st.deta_dgamma, st.tau, st.dtau_dphi,
                       st.dtau_dgamma)
        res = tuple(np.array(x, dtype=np.float64) for x in res)
        for x, v in zip(res, rest_values):
            x[rest] = v
    return StressDerivatives(*(out(x, scalar) for x in res))
