r"""The blend of Eq. (10): the regime terms at a state, their blend, their shares and the
dominant regime.

This module is the one home of Eq. (10) in the package. Calibration (the regime shares of the
selection rule) and the continuum solvers call :func:`pressure_terms`, :func:`blend` and
:func:`pressure_shares` rather than writing the blend again.
"""

from __future__ import annotations

import enum
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ..parameters import ParameterSet
from .domain import check_params, out, state_inputs
from .equations import (intermediate_exponent, p_cohesive_1, p_cohesive_2, p_inertial,
                        p_intermediate, p_quasistatic)

__all__ = ["PressureTerms", "pressure_terms", "blend", "PressureShares", "pressure_shares",
           "Regime", "regime"]


class PressureTerms(NamedTuple):
    """The regime terms of Eq. (10) at a state (scaled pressures, broadcast arrays)."""

    above: np.ndarray          #: phi >= phi_c (additive branch of Eq. 10)
    quasistatic: np.ndarray    #: p_QS, Eq. (7)/(20); 0 below phi_c
    intermediate: np.ndarray   #: p_int, Eq. (8)/(21)
    inertial: np.ndarray       #: p_inert, Eq. (9)/(22); inf above phi_c (unused there)
    cohesive_1: np.ndarray     #: p_coh,1, Eq. (11)/(23); 0 above phi_c and at Bo* = 0
    cohesive_2: np.ndarray     #: p_coh,2, Eq. (12)/(24); 0 at Bo* = 0


def _harmonic(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(1/a + 1/b)^-1 for a, b >= 0, 0 where both vanish, b where a is infinite."""
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        s = a + b
        h = np.where(np.isinf(a), b, a * (b / s))
    return np.where(s > 0.0, h, 0.0)


def _pressure_terms(phi, g, b, params: ParameterSet) -> PressureTerms:
    """The terms on float64 arrays, without validation (constants required where used)."""
    phi_c, chi, eps, a_qs, a_int = params.require("phi_c", "chi", "eps", "alpha_qs",
                                                  "alpha_int")
    phi, g, b = np.broadcast_arrays(phi, g, b)
    above = phi >= phi_c
    below = ~above
    cohesive = b > 0.0
    p_int = p_intermediate(g, eps, chi, a_int)
    p_qs = np.where(above, p_quasistatic(phi, phi_c, eps, a_qs), 0.0)
    p_inert = np.zeros_like(phi)
    p_coh1 = np.zeros_like(phi)
    p_coh2 = np.zeros_like(phi)
    if np.any(below):
        (a_inert,) = params.require("alpha_inert")
        with np.errstate(divide="ignore"):
            p_inert = np.where(below, p_inertial(phi, g, phi_c, chi, a_inert), np.inf)
    if np.any(cohesive):
        (a_coh2,) = params.require("alpha_coh2")
        p_coh2 = p_cohesive_2(b, eps, chi, a_coh2)
        if np.any(cohesive & below):
            phi_a, a_coh1 = params.require("phi_a", "alpha_coh1")
            with np.errstate(divide="ignore", invalid="ignore"):
                p_coh1 = np.where(below, p_cohesive_1(phi, b, phi_c, phi_a, a_coh1), 0.0)
    return PressureTerms(above, p_qs, p_int, p_inert, p_coh1, p_coh2)


def pressure_terms(phi: ArrayLike, gamma_hat: ArrayLike, bond: ArrayLike, params: ParameterSet,
                   *, check: bool = True) -> PressureTerms:
    r"""The regime terms of Eq. (10) at each state: p_QS, p_int, p_inert, p_coh,1, p_coh,2.

    Parameters
    ----------
    phi, gamma_hat, bond : array_like
        State (as for :func:`~cohesive_rheology.pressure`; gamma_hat >= 0).
    params : ParameterSet
        Model constants.
    check : bool, default True
        Validate the inputs.

    Returns
    -------
    PressureTerms
        Named tuple of broadcast arrays; :func:`blend` turns it into the pressure.

    Examples
    --------
    >>> import cohesive_rheology as cr
    >>> ps = cr.parameter_set("hertz-vdw", mu=0.1)
    >>> t = cr.pressure_terms(0.58, 1e-3, 5e-5, ps)
    >>> bool(t.above), float(t.quasistatic)
    (False, 0.0)
    >>> abs(float(cr.blend(t)) / cr.pressure(0.58, 1e-3, 5e-5, ps) - 1) < 1e-12
    True
    """
    check_params(params)
    phi, g, b, _ = state_inputs(phi, gamma_hat, bond, check=check, all_rates=True)
    return _pressure_terms(phi, g, b, params)


def blend(terms: PressureTerms) -> np.ndarray:
    r"""Eq. (10): the blended pressure of the regime terms (Eq. 6 at Bo* = 0).

    .. math::

        \hat p = \begin{cases}
            \hat p_{QS} + (\hat p_{int} + \hat p_{coh,2}) & \phi \ge \phi_c \\
            \left[(\hat p_{inert} + \hat p_{coh,1})^{-1} + (\hat p_{int} + \hat p_{coh,2})^{-1}
            \right]^{-1} & \phi < \phi_c
        \end{cases}

    Additive above phi_c, harmonic below (0 where both branches vanish, the static noncohesive
    limit below phi_c).

    Examples
    --------
    >>> import cohesive_rheology as cr
    >>> ps = cr.parameter_set("hertz-vdw", mu=0.1)
    >>> float(cr.blend(cr.pressure_terms(0.58, 0.0, 0.0, ps)))   # at rest below phi_c
    0.0
    """
    branch_b = terms.intermediate + terms.cohesive_2
    return np.where(terms.above, terms.quasistatic + branch_b,
                    _harmonic(terms.inertial + terms.cohesive_1, branch_b))


def _pressure_and_derivatives(phi, g, b, params: ParameterSet, terms: bool = False):
    """p of Eq. (10) and its partial derivatives in phi and gamma_hat (float64 arrays, no
    validation); with ``terms`` also the :class:`PressureTerms`. At gamma_hat = 0 the
    derivatives are the limits gamma_hat -> 0+; at phi_c the phi-derivative is the
    quasistatic-side one."""
    t = _pressure_terms(phi, g, b, params)
    p = blend(t)
    phi_c, chi, eps, a_qs, a_int = params.require("phi_c", "chi", "eps", "alpha_qs",
                                                  "alpha_int")
    phi, g, b = np.broadcast_arrays(phi, g, b)
    above = t.above
    below = ~above
    m = intermediate_exponent(eps, chi)
    with np.errstate(divide="ignore"):
        dbb_dg = a_int * m * g ** (m - 1.0)   # d p_int / d gamma_hat (Eq. 8); inf at 0 if m < 1
        s_up = np.where(above, phi - phi_c, 1.0)
        dp_dphi_up = np.where(s_up > 0, a_qs * eps * s_up ** (eps - 1.0),
                              np.inf if eps < 1.0 else (a_qs if eps == 1.0 else 0.0))
    dp_dphi = np.where(above, dp_dphi_up, 0.0)
    dp_dg = np.where(above, dbb_dg, 0.0)
    if np.any(below):
        (a_inert,) = params.require("alpha_inert")
        s = np.where(below, phi_c - phi, 1.0)
        with np.errstate(invalid="ignore", divide="ignore"):
            # branch a = p_inert + p_coh,1 and its derivatives (Eqs. 9, 11)
            aa = np.where(below, t.inertial, 0.0)
            da_dphi = aa * chi / s
            da_dg = 2.0 * a_inert * g / s ** chi
            if np.any((b > 0.0) & below):
                phi_a, a_coh1 = params.require("phi_a", "alpha_coh1")
                aa = aa + t.cohesive_1
                da_dphi = da_dphi + a_coh1 * b * np.sign(phi - phi_a) / s + t.cohesive_1 / s
            bb = t.intermediate + t.cohesive_2
            den = aa + bb
            r = np.where(den > 0, aa / den, 0.0)   # dp/db = r^2
            q = np.where(den > 0, bb / den, 0.0)   # dp/da = q^2
            dp_dphi_lo = q * q * da_dphi
            # r^2 dp_int/dg is inf at rest when m < 1 and r > 0, even where r^2 underflows
            dp_dg_lo = q * q * da_dg + np.where(
                r > 0, np.where(np.isinf(dbb_dg), np.inf, r * r * dbb_dg), 0.0)
        dp_dphi = np.where(below, dp_dphi_lo, dp_dphi)
        dp_dg = np.where(below, dp_dg_lo, dp_dg)
    if terms:
        return p, dp_dphi, dp_dg, t
    return p, dp_dphi, dp_dg


class PressureShares(NamedTuple):
    """Share of each regime term in the blended pressure of Eq. (10) (each in [0, 1], sum 1)."""

    quasistatic: np.ndarray
    intermediate: np.ndarray
    inertial: np.ndarray
    cohesive_1: np.ndarray
    cohesive_2: np.ndarray


def pressure_shares(phi: ArrayLike, gamma_hat: ArrayLike, bond: ArrayLike,
                    params: ParameterSet, *, check: bool = True) -> PressureShares:
    r"""Share of each regime term in the blended pressure of Eq. (10) at each point.

    Above phi_c (additive blend): term / p. Below phi_c (harmonic blend p = a b / (a + b),
    a = p_inert + p_coh,1, b = p_int + p_coh,2): branch a carries weight b / (a + b) and branch b
    weight a / (a + b) (d ln p / d ln a and d ln p / d ln b), split within a branch in
    proportion to its terms. The shares lie in [0, 1] and sum to 1 at every point, also at
    rest (where a vanishing branch gets its limit weight).

    Parameters
    ----------
    phi, gamma_hat, bond : array_like
        State (gamma_hat >= 0).
    params : ParameterSet
        Model constants.
    check : bool, default True
        Validate the inputs.

    Returns
    -------
    PressureShares
        Named tuple of arrays (``._asdict()`` gives a dict keyed by term).

    Examples
    --------
    >>> import cohesive_rheology as cr
    >>> ps = cr.parameter_set("hertz-vdw", mu=0.1)
    >>> s = cr.pressure_shares(0.55, 1e-4, 0.0, ps)
    >>> float(s.inertial) > 0.9, abs(sum(float(x) for x in s) - 1) < 1e-12
    (True, True)
    """
    check_params(params)
    phi, g, b, scalar = state_inputs(phi, gamma_hat, bond, check=check, all_rates=True)
    t = _pressure_terms(phi, g, b, params)
    with np.errstate(divide="ignore", invalid="ignore"):
        br_a = t.inertial + t.cohesive_1
        br_b = t.intermediate + t.cohesive_2
        tot_up = t.quasistatic + br_b
        # both branches 0 (at rest without cohesion): a ~ g^2 << b ~ g^m, so branch a has
        # weight 1; branch a = 0 (at rest at phi_a): p_inert is all of it as g -> 0
        wa = np.where(np.isinf(br_a), 0.0,
                      np.where(br_a + br_b > 0, br_b / (br_a + br_b), 1.0))
        wb = 1.0 - wa
        fa_inert = np.where(np.isinf(br_a), 1.0, np.where(br_a > 0, t.inertial / br_a, 1.0))
        fb_int = np.where(br_b > 0, t.intermediate / br_b, 1.0)
        shares = (
            np.where(t.above, t.quasistatic / tot_up, 0.0),
            # tot_up = 0 only at phi_c at rest without cohesion, where p -> p_int
            np.where(t.above, np.where(tot_up > 0, t.intermediate / tot_up, 1.0), wb * fb_int),
            np.where(t.above, 0.0, wa * fa_inert),
            np.where(t.above, 0.0, wa * (1.0 - fa_inert)),
            np.where(t.above, t.cohesive_2 / tot_up, wb * (1.0 - fb_int)),
        )
    return PressureShares(*(out(np.nan_to_num(v, nan=0.0), scalar) for v in shares))


class Regime(str, enum.Enum):
    """Flow regimes of the paper's regime map (Sec. III)."""

    QUASISTATIC = "quasistatic"
    INTERMEDIATE = "intermediate"
    INERTIAL = "inertial"
    COHESIVE = "cohesive"

    def __str__(self) -> str:  # pragma: no cover - trivial
        return self.value


def regime(phi: ArrayLike, gamma_hat: ArrayLike, bond: ArrayLike, params: ParameterSet, *,
           check: bool = True):
    """Which regime dominates the blended pressure of Eq. (10) at each point.

    Above phi_c (additive blend) the largest of p_QS, p_int and p_coh,2 dominates. Below phi_c
    (harmonic blend) the smaller branch controls: if p_inert + p_coh,1 < p_int + p_coh,2 the flow
    is inertial or cohesive (whichever of p_inert, p_coh,1 is larger), otherwise intermediate or
    cohesive (whichever of p_int, p_coh,2 is larger).

    Returns
    -------
    Regime or ndarray of str
        A :class:`Regime` for scalar input; an array of the regime names ('quasistatic',
        'intermediate', 'inertial', 'cohesive') otherwise (they compare equal to Regime members).

    Examples
    --------
    >>> import cohesive_rheology as cr
    >>> ps = cr.parameter_set("hertz-vdw", mu=0.1)
    >>> cr.regime(0.55, 1e-6, 5e-5, ps).value
    'cohesive'
    """
    check_params(params)
    phi, g, b, scalar = state_inputs(phi, gamma_hat, bond, check=check, all_rates=True)
    above, p_qs, p_int, p_inert, p_coh1, p_coh2 = _pressure_terms(phi, g, b, params)
    names = np.array([r.value for r in Regime])
    # index: 0 QS, 1 INT, 2 INERT, 3 COH
    # all three 0 only at phi_c at rest without cohesion, where p -> p_int: intermediate
    qs_wins = (p_qs >= p_int) & (p_qs >= p_coh2) & (p_qs > 0.0)
    above_idx = np.where(qs_wins, 0, np.where(p_int >= p_coh2, 1, 3))
    br_a, br_b = p_inert + p_coh1, p_int + p_coh2
    # both 0 at rest without cohesion: the limit (p_inert ~ g^2 << p_int ~ g^m) is inertial
    branch_a_small = (br_a < br_b) | ((br_a == 0.0) & (br_b == 0.0))
    below_idx = np.where(branch_a_small, np.where(p_inert >= p_coh1, 2, 3),
                         np.where(p_int >= p_coh2, 1, 3))
    idx = np.where(above, above_idx, below_idx)
    if scalar:
        return Regime(names[int(idx)])
    return names[idx]
