"""The static limit: the closures at gamma_hat = 0 (cells at rest) and their derivatives.

Every value at rest must be the limit gamma_hat -> 0+ at fixed (phi, Bo*), and no output may be NaN
for a valid input (the compiled CFD kernels mirror these values).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import cohesive_rheology as cr
from cohesive_rheology.closures import fused

HERTZ = cr.parameter_set("hertz-vdw", mu=0.1)                      # m = 1.043 > 1
HOOKE = cr.parameter_set("hookean-vdw", mu=0.1)                     # m = 0.649 < 1
HOOKE_03 = dataclasses.replace(cr.parameter_set("hookean-vdw", mu=0.3), alpha_inert=0.1,
                               alpha_coh2=0.02)                     # eps < 1; test values
ROGNON = dataclasses.replace(cr.parameter_set("hookean-rognon", mu=0.1), alpha_inert=0.13)
SETS = [HERTZ, HOOKE, HOOKE_03, ROGNON]
# exponents chosen so that every rate term converges fast (m = 0.5, 1, 1.5 and beta_1 = 1, 2):
# the limits at 0 are then checked against the derivative at small positive rates
NICE = [dataclasses.replace(HERTZ, eps=e, chi=c, beta_1=b1) for e, c, b1 in
        ((1.0, 3.0, 2.0), (1.0, 1.0, 1.0), (3.0, 1.0, 2.0))]

OUTPUTS = ("p", "dp_dphi", "dp_dgamma", "eta", "deta_dphi", "deta_dgamma", "tau", "dtau_dphi",
           "dtau_dgamma", "inertial")


def _phis(ps):
    return np.array([0.02, 0.3, ps.phi_a, 0.52, 0.56, ps.phi_c - 1e-9, ps.phi_c, ps.phi_c + 1e-9,
                     0.64, cr.PHI_MAX * (1 - 1e-12)])


@pytest.mark.parametrize("ps", SETS + NICE)
@pytest.mark.parametrize("bond", [0.0, 1e-300, 1e-12, 5e-5, 1.0])
def test_no_nan_at_rest_any_path(ps, bond):
    phi = _phis(ps)
    st = cr.static_limit(phi, bond, ps)
    for name in OUTPUTS:
        assert not np.any(np.isnan(getattr(st, name))), name
    for fast in (True, False):
        fused.USE_FAST = fast
        try:
            for f in (cr.pressure, cr.stress_ratio, cr.shear_stress, cr.inertial_number):
                v = f(phi, 0.0, bond, ps, check=False)
                assert not np.any(np.isnan(v)), (f.__name__, fast)
        finally:
            fused.USE_FAST = True
    for f in (cr.pressure_derivatives, cr.stress_derivatives, cr.well_posedness):
        for x in f(phi, 0.0, bond, ps, check=False):
            assert not np.any(np.isnan(x)), f.__name__


@pytest.mark.parametrize("ps", SETS)
@pytest.mark.parametrize("bond", [0.0, 5e-5])
def test_public_functions_return_the_static_limit(ps, bond):
    phi = _phis(ps)
    st = cr.static_limit(phi, bond, ps)
    mixed = np.where(np.arange(phi.size) % 2 == 0, 0.0, 1e-3)   # rest and flow in one call
    rest = mixed == 0.0
    for fast in (True, False):
        fused.USE_FAST = fast
        try:
            assert np.array_equal(cr.stress_ratio(phi, 0.0, bond, ps), st.eta)
            assert np.array_equal(cr.shear_stress(phi, 0.0, bond, ps), st.tau)
            assert np.array_equal(cr.inertial_number(phi, 0.0, bond, ps), st.inertial)
            # (the fused path floors |phi - phi_c| at 1e-300: p_QS of 1e-300 at phi_c)
            assert np.allclose(cr.pressure(phi, 0.0, bond, ps), st.p, rtol=1e-14, atol=1e-250)
            e = cr.stress_ratio(phi, mixed, bond, ps)
            assert np.array_equal(e[rest], st.eta[rest])
            assert np.array_equal(e[~rest], cr.stress_ratio(phi[~rest], 1e-3, bond, ps))
        finally:
            fused.USE_FAST = True
    sd = cr.stress_derivatives(phi, 0.0, bond, ps)
    pd = cr.pressure_derivatives(phi, 0.0, bond, ps)
    for a, b in zip(sd, (st.eta, st.deta_dphi, st.deta_dgamma, st.tau, st.dtau_dphi,
                         st.dtau_dgamma)):
        assert np.array_equal(a, b)
    assert np.array_equal(pd.dp_dphi, st.dp_dphi) and np.array_equal(pd.dp_dgamma, st.dp_dgamma)
    assert type(cr.stress_ratio(0.6, 0.0, bond, ps)) is float


@pytest.mark.parametrize("ps", SETS)
@pytest.mark.parametrize("bond", [0.0, 1e-8, 5e-5, 1e-2])
def test_continuity_as_rate_goes_to_zero(ps, bond):
    """p, eta, tau and I at gamma_hat -> 0+ tend to their values at 0 (rate terms ~ g^m)."""
    phi = _phis(ps)
    st = cr.static_limit(phi, bond, ps)
    finite = np.isfinite(st.eta)
    for g in (1e-60, 1e-80, 1e-100):
        # the slowest rate term is p_int ~ g^m (m >= 0.649) against p0, or I ~ g^(1 - m/2)
        tol = 1e-12
        assert np.allclose(cr.pressure(phi, g, bond, ps), st.p, rtol=tol, atol=1e-30)
        assert np.allclose(cr.stress_ratio(phi, g, bond, ps)[finite], st.eta[finite], rtol=tol)
        assert np.allclose(cr.shear_stress(phi, g, bond, ps), st.tau, rtol=tol, atol=1e-30)
        assert np.allclose(cr.inertial_number(phi, g, bond, ps), st.inertial, rtol=1e-9,
                           atol=1e-9)
    # where eta0 is infinite (van der Waals at phi_a) it grows without bound as g -> 0
    if np.any(~finite):
        e = [cr.stress_ratio(phi[~finite], g, bond, ps) for g in (1e-20, 1e-40, 1e-60)]
        assert np.all(e[0] < e[1]) and np.all(e[1] < e[2]) and np.all(e[2] > 1e60)


def test_static_values_against_the_equations():
    # above phi_c, Bo* = 0: p_QS (Eq. 7/20) and the yield stress ratio eta_s (Eq. 14 at I = 0)
    st = cr.static_limit(0.63, 0.0, HERTZ)
    assert st.p == pytest.approx(0.19 * 0.016 ** 1.56, rel=1e-13)
    assert st.eta == 0.268 and st.inertial == 0.0
    # below phi_c, Bo* = 0: no load, and I tends to the Bagnold value of Eq. (9)
    st = cr.static_limit(0.58, 0.0, HERTZ)
    i_b = (0.614 - 0.58) ** (1.43 / 2) / np.sqrt(0.13)
    assert st.p == 0.0 and st.tau == 0.0
    assert st.inertial == pytest.approx(i_b, rel=1e-14)
    assert st.eta == pytest.approx(0.268 + 0.27 * i_b / (0.32 + i_b), rel=1e-14)
    # below phi_c with cohesion: Eq. (18) with the harmonic blend of Eqs. (11), (12)
    b = 5e-5
    a, c = 0.15 * b * 0.13 / 0.034, 0.006 * b ** (1.56 / 2.99)
    p0 = a * c / (a + c)
    st = cr.static_limit(0.58, b, HERTZ)
    assert st.p == pytest.approx(p0, rel=1e-13)
    assert st.eta == pytest.approx(0.268 + 0.23 * 0.58 * b / p0, rel=1e-13)
    assert st.tau == pytest.approx(0.268 * p0 + 0.23 * 0.58 * b, rel=1e-13)
    # Rognon (Eq. 26): alpha_5 (phi - phi_a) phi in place of alpha_3 phi
    st = cr.static_limit(0.56, b, ROGNON)
    assert st.eta == pytest.approx(ROGNON.eta_s + 10.3 * 0.06 * 0.56 * b / st.p, rel=1e-13)
    # van der Waals at phi_a: the cohesion has nothing to lean on; tau stays finite
    st = cr.static_limit(HERTZ.phi_a, b, HERTZ)
    assert st.p == 0.0 and st.eta == np.inf and st.tau == pytest.approx(0.23 * 0.45 * b)
    # d p / d gamma_hat at rest: +inf where m < 1 (Hookean), 0 where m > 1 (Hertz mu = 0.1)
    assert cr.static_limit(0.63, 0.0, HOOKE).dp_dgamma == np.inf
    assert cr.static_limit(0.63, 0.0, HERTZ).dp_dgamma == 0.0


def _fd(f, x, h):
    return (f(x + h) - f(x - h)) / (2 * h)


@pytest.mark.parametrize("ps", SETS + NICE)
@pytest.mark.parametrize("bond", [0.0, 5e-5])
def test_phi_derivatives_at_rest_match_finite_differences(ps, bond):
    phi = np.array([0.52, 0.56, 0.59, ps.phi_c - 2e-3, ps.phi_c + 2e-3, 0.64])
    st = cr.static_limit(phi, bond, ps)
    h = 1e-7
    for name, f in (("dp_dphi", cr.pressure), ("deta_dphi", cr.stress_ratio),
                    ("dtau_dphi", cr.shear_stress)):
        fd = _fd(lambda x: f(x, 0.0, bond, ps), phi, h)
        assert np.allclose(getattr(st, name), fd, rtol=1e-6, atol=1e-12), name


@pytest.mark.parametrize("ps", NICE)
@pytest.mark.parametrize("bond", [0.0, 5e-5])
def test_rate_derivatives_at_rest_are_the_limits(ps, bond):
    """d/d gamma_hat at 0 equals the analytic derivative as g -> 0+ and a one-sided difference."""
    phi = np.array([0.52, 0.56, 0.59, ps.phi_c - 2e-3, ps.phi_c, ps.phi_c + 2e-3, 0.64])
    st = cr.static_limit(phi, bond, ps)
    g = 1e-40
    sd = cr.stress_derivatives(phi, g, bond, ps)
    pd = cr.pressure_derivatives(phi, g, bond, ps)
    for name, val in (("dp_dgamma", pd.dp_dgamma), ("deta_dgamma", sd.deta_dgamma),
                      ("dtau_dgamma", sd.dtau_dgamma)):
        lim = getattr(st, name)
        fin = np.isfinite(lim)
        assert np.allclose(val[fin], lim[fin], rtol=1e-4, atol=1e-9), name
        assert np.all(val[~fin] * np.sign(lim[~fin]) > 1e3), name   # diverging, same sign
    # one-sided differences from the rest values (the corrections go as h^(1/2) at worst here)
    h = 1e-13
    for name, f in (("deta_dgamma", cr.stress_ratio), ("dtau_dgamma", cr.shear_stress)):
        lim = getattr(st, name)
        fin = np.isfinite(lim)
        fd = (f(phi, h, bond, ps) - f(phi, 0.0, bond, ps)) / h
        assert np.allclose(fd[fin], lim[fin], rtol=1e-2, atol=1e-2), name


@pytest.mark.parametrize("ps", SETS)
def test_infinite_rate_derivatives_have_the_sign_of_the_flow_side(ps):
    """Where a d/d gamma_hat at rest is +-inf, the derivative at small rates grows, same sign."""
    phi = np.array([0.52, 0.56, 0.59, ps.phi_c + 2e-3, 0.64])
    for bond in (0.0, 5e-5):
        st = cr.static_limit(phi, bond, ps)
        sd = [cr.stress_derivatives(phi, g, bond, ps) for g in (1e-30, 1e-60, 1e-90)]
        for name in ("deta_dgamma", "dtau_dgamma"):
            lim = getattr(st, name)
            inf = np.isinf(lim)
            v = [getattr(s, name)[inf] * np.sign(lim[inf]) for s in sd]
            assert np.all(v[0] < v[1]) and np.all(v[1] < v[2]), (name, bond)


def test_volume_fraction_at_rest_inverts_the_static_pressure():
    for ps in SETS:
        phi = np.linspace(ps.phi_c + 1e-3, 0.66, 7)
        p = cr.pressure(phi, 0.0, 0.0, ps)
        assert np.allclose(cr.volume_fraction(p, 0.0, 0.0, ps), phi, atol=1e-12)
        phi = np.linspace(max(ps.phi_a, 0.5) + 0.01, 0.66, 9)
        p = cr.pressure(phi, 0.0, 5e-5, ps)
        assert np.allclose(cr.volume_fraction(p, 0.0, 5e-5, ps), phi, atol=1e-9)


@pytest.mark.parametrize("ps", SETS)
def test_shares_and_regime_at_rest_are_the_limits(ps):
    phi = _phis(ps)
    for bond in (0.0, 5e-5):
        s0 = cr.pressure_shares(phi, 0.0, bond, ps)
        s1 = cr.pressure_shares(phi, 1e-60, bond, ps)
        assert np.allclose(sum(s0), 1.0, rtol=1e-12)
        assert np.allclose(np.array(s0), np.array(s1), atol=1e-9)
        assert np.array_equal(cr.regime(phi, 0.0, bond, ps), cr.regime(phi, 1e-60, bond, ps))
    assert cr.regime(0.58, 0.0, 0.0, ps) == cr.Regime.INERTIAL
    assert cr.regime(0.58, 0.0, 5e-5, ps) == cr.Regime.COHESIVE
